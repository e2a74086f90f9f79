"""The tuner contract: what every tuner is and how it is driven.

The budget boundary (:mod:`.budget`), the :class:`~tuners.contract.base.Tuner`
base class and its result (:mod:`.base`), the ask/tell session (:mod:`.session`),
JSON checkpoints (:mod:`.checkpoint`, :mod:`.serial`), the registry
(:mod:`.registry`), the global-RNG guard (:mod:`.rng`) and the conformance suite
every tuner must pass (:mod:`.conformance`). This room imports nothing else of
the package and nothing of ``wmr_gym`` (``tests/test_layout.py`` checks it).
"""

"""The run harness: result rows, cells, the runner, the store, provenance, committed cells, the shared CLI flags.

It builds objectives with ``wmr_gym`` and tuners through the registry, runs cells
on processes or a cluster, and stores one row per cell (:mod:`.rows`, :mod:`.cells`,
:mod:`.runner`, :mod:`.store`, :mod:`.provenance`, :mod:`.committed_cells`,
:mod:`.cli`, :mod:`.export`).
"""

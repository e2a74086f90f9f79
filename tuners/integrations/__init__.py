"""Our tuners inside other frameworks: an Optuna sampler (:mod:`tuners.integrations.optuna`)."""

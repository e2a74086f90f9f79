"""Our tuners inside other frameworks: Optuna samplers (:mod:`.optuna`) and Nevergrad optimizers (:mod:`.nevergrad`)."""

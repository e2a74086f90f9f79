"""The simulator's loops: the compiled kernel (:mod:`.compiled`), the readable numpy loop
(:mod:`.numpy_loop`), the layout of their accumulators and traces (:mod:`.layout`), and the
independent solve_ivp oracle both are checked against (:mod:`wmr_gym.oracle`)."""

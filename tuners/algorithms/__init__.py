"""The tuning algorithms: each imports the tuner contract and its own third-party library only.

GWO and IGWO (:mod:`.gwo`), PSO (:mod:`.pso`), the reference optimisers CMA-ES, DE,
random and Sobol search (:mod:`.reference`), Optuna's samplers (:mod:`.optuna_samplers`),
Nevergrad's NGOpt (:mod:`.ngopt`), the stable-baselines3 agents PPO, SAC and TD3
on one base (:mod:`.sb3_base`, :mod:`.ppo`, :mod:`.offpolicy`, :mod:`.one_step_env`, with the
one reward vocabulary in :mod:`.rewards`), and the gradient tuners L-BFGS-B and DiffTune
(:mod:`.gradient`). An objective may offer a native vector env (``native_vector_env``) and
exact gradients (``value_and_grad``); the RL and gradient tuners use them when present, so
no algorithm imports ``wmr_gym``.
"""

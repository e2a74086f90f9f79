"""The tuning algorithms: each imports the tuner contract and its own third-party library only.

GWO and IGWO (:mod:`.gwo`), PSO (:mod:`.pso`), the reference optimisers CMA-ES, DE,
random and Sobol search (:mod:`.reference`), Optuna's samplers (:mod:`.optuna_samplers`),
Nevergrad's NGOpt (:mod:`.ngopt`), and the stable-baselines3 agents PPO, SAC and TD3
on one base (:mod:`.sb3_base`, :mod:`.ppo`, :mod:`.offpolicy`, :mod:`.one_step_env`).
An objective may offer a native vector env (``native_vector_env``); the RL tuners
use it when present, so no algorithm imports ``wmr_gym``.
"""

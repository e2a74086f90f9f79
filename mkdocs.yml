site_name: WMRTrack
site_description: Trajectory tracking of a wheeled mobile robot under a hybrid FOPID-LQR controller, and the tuners of its gains
docs_dir: docs
site_dir: site
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            heading_level: 2
markdown_extensions:
  - tables
  - admonition
  - toc:
      permalink: true
nav:
  - Home: index.md
  - Tune your robot: tune-your-robot.md
  - On a ROS 2 robot: ros2.md
  - Refine on the robot: refine.md
  - User guide: guide.md
  - Tuners: tuners.md
  - Experiments: experiments.md
  - Results:
      - Overview: results.md
      - Tuners at equal budget: results/compare.md
      - BBOB: results/bbob.md
      - The paper's comparisons: results/reproduce.md
      - Robust against nominal: results/robust.md
      - A gain policy: results/contextual.md
      - Torque limits, Pareto: results/limits.md
      - RL against metaheuristics: results/study.md
      - The NMPC: results/nmpc.md
      - Transfer to physics: results/transfer.md
      - Exact gradients: results/gradients.md
      - Which controller, auto: results/which.md
      - The runtime tracker: results/tracker.md
      - A tune you can trust: results/tune.md
      - Nav2's RPP: results/nav2.md
      - Refinement: results/refine.md
      - Study: results/study/report.md
      - Study mirror: results/study/mirror.md
      - First study: results/study_first/report.md
      - Settings search: results/study_search.md
      - Settings search, wide box: results/study_search_wide.md
      - Torque limits: results/limits_torque.md
      - Force limits: results/limits_force.md
      - Pareto, lqr_fopid: results/pareto_lqr_fopid.md
      - Pareto, bsc_fopid: results/pareto_bsc_fopid.md
      - Hardware budgets: results/hardware/README.md
      - auto against the winners: results/auto.md
      - Which controller for my robot: results/which/report.md
      - Which controller, rpp against rpp_nav2: results/which_rpp/report.md
      - Refinement on stand-in robots: results/refine/report.md
      - Transfer: results/transfer/report.md
      - Transfer, how to read: results/transfer/README.md
      - Transfer, two-motor design: results/transfer_two_motor/report.md
      - Transfer, two-motor design, how made: results/transfer_two_motor/README.md
      - NMPC reproduction: results/nmpc/reproduce_report.md
      - Reproduction, compute per step: results/nmpc/reproduce_compute.md
      - NMPC mismatch: results/nmpc/mismatch.md
      - NMPC timing: results/nmpc/timing.md
      - Gradients, oracle: results/gradients/oracle.md
      - Gradients, targets: results/gradients/targets.md
      - Gradients, plant sensitivity: results/gradients/plant_sensitivity.md
      - Gradients, compare: results/gradients/compare_summary.md
      - "Provenance: study": results/study/provenance.md
      - "Provenance: which": results/which/provenance.md
      - "Provenance: rpp against rpp_nav2": results/which_rpp/provenance.md
      - "Provenance: transfer": results/transfer/provenance.md
      - "Provenance: transfer, two-motor": results/transfer_two_motor/provenance.md
      - "Provenance: refinement": results/refine/provenance.md
      - "Provenance: hardware budgets": results/hardware/provenance.md
      - "Provenance: auto": results/auto/provenance.md
  - Speed: speed.md
  - Readings of the paper: readings.md
  - Architecture: architecture.md
  - Design: design.md
  - Decisions:
      - Index: decisions/README.md
      - "0001: Eleven gains, with R left/right symmetric": decisions/0001-eleven-gains-with-symmetric-r.md
      - "0002: Fractional operators: Caputo, by a sum of exponentials over the whole history": decisions/0002-fractional-operators-by-sum-of-exponentials.md
      - "0003: The LQR tracks with a feed-forward, and the paper's torques are not reachable": decisions/0003-feed-forward-and-the-torque-floor.md
      - "0004: A run that leaves the physical range diverges (the runaway rule)": decisions/0004-the-runaway-rule.md
      - "0005: One compiled kernel per run, the numpy loop its readable twin": decisions/0005-one-compiled-kernel-per-run.md
      - "0006: The numpy loop calls libm for its per-step transcendental functions": decisions/0006-the-numpy-loop-calls-libm.md
      - "0007: numba's disk cache is keyed by the package's sources": decisions/0007-kernel-cache-keyed-by-the-sources.md
      - "0008: The compiled loop calls the paper's laws and plant directly": decisions/0008-direct-calls-for-the-paper-pair.md
      - "0009: Tuners are compared as independent samples": decisions/0009-unpaired-statistics.md
      - "0010: The results store is SQLite": decisions/0010-sqlite-results-store.md
      - "0011: A method's version is part of its cells' key": decisions/0011-method-versions-in-the-cell-key.md
      - "0012: A golden-results tripwire holds absolute numbers": decisions/0012-golden-results-tripwire.md
      - "0013: Ask/tell by inversion of control; checkpoints are event logs": decisions/0013-ask-tell-by-inversion-of-control.md
      - "0014: Constraints by Deb's feasibility rules, folded into one number": decisions/0014-feasibility-rules-over-a-penalty.md
      - "0015: Problems that discriminate: a wide box under a force limit, and BSC-FOPID": decisions/0015-the-wide-box-and-its-force-limit.md
      - "0016: The study scores the log of the cost": decisions/0016-scores-on-the-log-of-the-cost.md
      - "0017: Finished cells are committed as sorted, compressed text": decisions/0017-committed-cells-as-compressed-text.md
      - "0018: The single-episode path: build the controller in numpy, fill the FOPID block compiled": decisions/0018-the-single-episode-path.md
      - "0019: One SB3 adapter and one reward vocabulary, with the RL tuners": decisions/0019-one-sb3-adapter-one-reward-vocabulary.md
      - "0020: Exact gradients by the complex step through twins of the compiled loop": decisions/0020-exact-gradients-by-the-complex-step.md
      - "0021: The NMPC solves by SQP with qrqp, multiple shooting, N = 10": decisions/0021-nmpc-sqp-with-qrqp.md
      - "0022: The NMPC predicts with the plant's own inputs": decisions/0022-the-nmpc-predicts-with-the-plants-inputs.md
      - "0023: Four commands to two motors: the motors carry the wheel torques": decisions/0023-four-commands-to-two-motors.md
      - "0024: One LQR solve for every batch size": decisions/0024-one-lqr-solve-for-every-batch.md
      - "0025: A robot's file has two inertias, and `tune` tunes robustly by default": decisions/0025-two-inertias-and-robust-tuning-by-default.md
      - "0026: A trust region for BO (`turbo`), measured before it was added": decisions/0026-turbo-for-the-wide-boxes.md
      - "0027: `tune` writes one run a folder": decisions/0027-one-run-a-folder.md
      - "0028: The gains file hashes the reference's definition, not its samples": decisions/0028-the-gains-file-hashes-the-reference-definition.md
      - "0029: Bit checks run with numpy's own SIMD functions off where it has them": decisions/0029-bit-checks-where-numpy-has-its-own-simd.md
      - "0030: The runtime tracker is the simulator's own controller at n = 1": decisions/0030-the-tracker-is-the-simulators-controller.md
      - "0031: The LQR laws design a discrete-time LQR on the two-motor robot": decisions/0031-discrete-lqr-on-the-two-motor-model.md
      - "0032: Two pure pursuits: `rpp` on the clock, `rpp_nav2` on the path": decisions/0032-two-pure-pursuits.md
      - "0033: Numpy laws are batch-invariant": decisions/0033-batch-invariant-numpy-laws.md
      - "0034: Refinement on the robot is a pure function of its trials": decisions/0034-refinement-as-a-pure-function-of-its-trials.md
      - "0035: NGOpt runs under a scoped shim for Nevergrad's `float()` call": decisions/0035-the-ngopt-shim.md
      - "0036: The design says how things are; the decisions say how they came to be": decisions/0036-design-and-decisions-apart.md
  - API reference:
      - wmr_gym: api/wmr_gym.md
      - tuners: api/tuners.md
# the study's cells, the transfer rows and other data files are results for the code, not pages
exclude_docs: |
  results/**/cells/
  results/hardware/*/summary.md
  *.jsonl.gz
  *.sqlite*
  *.csv
  *.json
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn

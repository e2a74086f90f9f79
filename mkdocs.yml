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
  - Speed: speed.md
  - Readings of the paper: readings.md
  - Architecture: architecture.md
  - Design decisions: design.md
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

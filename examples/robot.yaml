# One tuning job: a 12 kg robot with 8 cm wheels and 5 N m motors on a path given as points.
# Run it with:  python -m tuners.tune examples/robot.yaml --out runs/tune
version: 1
robot:
  mass: 12.0            # kg
  body_inertia: 0.4     # kg m^2 about the vertical axis
  wheel_radius: 0.08    # m
  track: 0.40           # m between the wheels
  wheel_inertia: 0.002  # kg m^2 per wheel with its motor
motors:
  max_torque: 5.0       # N m per wheel
path:
  csv: path.csv         # columns x,y[,t] in m and s, relative to this file
  speed: 0.4            # m/s along the path
plant: physical
controller: lqr_fopid
tuner: cma
budget: 300
seed: 0

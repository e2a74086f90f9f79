# A small robot: 1 kg, 3 cm wheels, 1 N m motors, on the example's path at half its size and 0.15 m/s.
# Run it with:  python -m tuners.tune examples/robot_small.yaml --out runs/tune_small
version: 1
robot:
  mass: 1.0             # kg
  body_inertia: 0.01    # kg m^2 about the vertical axis
  wheel_radius: 0.03    # m
  track: 0.15           # m between the wheels
  wheel_inertia: 2.0e-5 # kg m^2 per wheel with its motor
  friction: 0.001       # N m s/rad
motors:
  max_torque: 1.0       # N m per wheel
path:
  csv: path_small.csv
  speed: 0.15           # m/s along the path
  accel: 0.2
plant: physical
controller: lqr_fopid
tuner: cma
budget: 300
seed: 0

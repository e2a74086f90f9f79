# The example robot with Nav2's Regulated Pure Pursuit as Nav2 runs it (rpp_nav2): tune writes a Nav2 file.
# Run it with:  python -m tuners.tune examples/robot_nav2.yaml --out runs/tune_nav2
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
controller: rpp_nav2
tuner: cma
budget: 300
seed: 0

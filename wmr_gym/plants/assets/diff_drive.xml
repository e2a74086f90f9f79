<!--
  WMRTrack's differential-drive robot for MuJoCo (docs/design.md §20), a template: every
  placeholder (a dollar sign and a name) is filled in by wmr_gym.plants.mujoco_robot.mjcf()
  from the nominal robot (paper Table 1), the run's PlantOptions factors and MujocoParams.

  A chassis with its centre of mass on the wheel axle, two hinge wheels driven by torque
  motors (each touches the floor at one point: its collision geom is a sphere of the wheel's
  radius, a thin tyre; a cylinder would touch at both edges of its tread and scrub when turning) (hinge damping: the wheel's viscous friction f), a frictionless ball caster in front
  and behind (the weight rests on the wheels; the casters catch pitch), and a floor whose
  friction is MujocoParams.floor_friction (set on the floor and on the tyres: MuJoCo takes the larger of
  two geoms' frictions). The chassis' inertial is set so that the whole
  robot has the paper's mass m and yaw inertia I about the axle centre.
-->
<mujoco model="wmrtrack_diff_drive">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="$timestep" integrator="implicitfast" cone="elliptic" impratio="$impratio" gravity="0 0 -9.81"/>
  <default>
    <geom solref="$solref 1" solimp="0.95 0.99 0.001"/>
  </default>
  <worldbody>
    <geom name="floor" type="plane" size="0 0 0.1" friction="$mu 0.005 0.0001" condim="3"/>
    <body name="chassis" pos="0 0 $wheel_radius">
      <freejoint name="root"/>
      <inertial pos="0 0 0" mass="$chassis_mass" diaginertia="$chassis_ixx $chassis_iyy $chassis_izz"/>
      <geom name="deck" type="box" size="0.15 0.1 0.02" pos="0 0 0.03" contype="0" conaffinity="0" rgba="0.3 0.4 0.8 1"/>
      <geom name="caster_front" type="sphere" size="$caster_radius" pos="$caster_x 0 $caster_z" priority="1" friction="0 0 0" rgba="0.6 0.6 0.6 1"/>
      <geom name="caster_back" type="sphere" size="$caster_radius" pos="-$caster_x 0 $caster_z" priority="1" friction="0 0 0" rgba="0.6 0.6 0.6 1"/>
      <body name="wheel_left" pos="0 $half_track 0">
        <joint name="left" type="hinge" axis="0 1 0" damping="$damping"/>
        <inertial pos="0 0 0" mass="$wheel_mass" diaginertia="$wheel_iperp $wheel_inertia $wheel_iperp"/>
        <geom name="tyre_left" type="sphere" size="$wheel_radius" condim="3" friction="$mu 0.005 0.0001" rgba="0.1 0.1 0.1 0"/>
        <geom name="rim_left" type="cylinder" size="$wheel_radius 0.01" zaxis="0 1 0" contype="0" conaffinity="0" rgba="0.1 0.1 0.1 1"/>
      </body>
      <body name="wheel_right" pos="0 -$half_track 0">
        <joint name="right" type="hinge" axis="0 1 0" damping="$damping"/>
        <inertial pos="0 0 0" mass="$wheel_mass" diaginertia="$wheel_iperp $wheel_inertia $wheel_iperp"/>
        <geom name="tyre_right" type="sphere" size="$wheel_radius" condim="3" friction="$mu 0.005 0.0001" rgba="0.1 0.1 0.1 0"/>
        <geom name="rim_right" type="cylinder" size="$wheel_radius 0.01" zaxis="0 1 0" contype="0" conaffinity="0" rgba="0.1 0.1 0.1 1"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="tau_L" joint="left" gear="1"/>
    <motor name="tau_R" joint="right" gear="1"/>
  </actuator>
</mujoco>

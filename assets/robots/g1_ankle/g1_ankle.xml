<!--
  g1_ankle.xml: a G1-class humanoid parallel ankle on a test stand, the testbed's second
  mechanism (issue 28). Like assets/ankle_fourbar.xml it is a 2-RSU linkage: two motors on the
  shank turn cranks, and rods with spherical ends push and pull two ball points on the foot.
  Where it differs from today's ankle is where the G1 class differs from the T1 class:

    - both motors sit side by side at the same height, high on the shank (the G1 carries its
      ankle motors up the calf, towards the knee), so the two legs are mirror images and the
      mechanism is symmetric: equal cranks and equal, long rods;
    - the ball points on the foot sit below the ankle centre as well as behind it, so pitching
      the foot moves them along x as well as z (the rods lean), where today's ankle has them at
      the height of the ankle centre;
    - the joint ranges are the G1's published ones: pitch -0.87267 .. +0.5236 rad, roll
      +/-0.2618 rad (a narrower roll range than today's +/-0.35).

  Sources. The joint ranges and the 50 N m ankle torque limit are the ones Unitree publishes
  for the G1 (its URDF/MJCF joint limits and the ankle actuators' ctrlrange). The linkage's
  lengths are not published as a drawing: they are estimates of the public design's
  proportions (motors near the top of a ~0.3 m calf, rods down the back of the calf to the
  heel), chosen so that no crank comes closer than ~30 degrees to dead centre anywhere in the
  joint ranges. Treat it as a G1-class mechanism, not as Unitree's part.

  Frames and conventions (as in assets/ankle_fourbar.xml)
    World = shank frame, origin at the ankle centre O (the intersection of the pitch and roll
    axes), x forward, y to the left, z up. Angles in radians. Joint vectors are (ankle_pitch,
    ankle_roll); actuator vectors are (motor_left, motor_right). The foot hangs on a passive
    universal joint at O: hinge ankle_pitch about y, then ankle_roll about the pitched x axis.

  Dimensions
    crank radius                   40 mm, both legs
    motor axes                     220 mm above O, 25 mm to each side, at x = -5 mm, both
                                   parallel to the pitch axis
    foot ball points               45 mm behind O, 25 mm to each side, 15 mm below O
    rod lengths                    235 mm, both legs: at qpos0 each crank points straight
                                   back (-x) and each rod hangs vertically from the crank tip
                                   (x = -45 mm) to its ball point, so the loops are closed at
                                   qpos0 and the cranks stand at 90 degrees to the rods
    pitch range                    -0.87267 .. +0.5236 rad (G1)
    roll range                     -0.2618 .. +0.2618 rad (G1)
    motor torque limit             50 N m (G1 ankle)
    reflected rotor inertia        0.02 kg m^2 as armature on each crank hinge (estimate: a
                                   smaller motor than the T1-class 0.03)
    masses                         foot 0.7 kg, cranks 0.12 kg, rods 0.08 kg; inertias from
                                   the geoms
    damping                        motors 0.05 N m s/rad, ankle hinges 0.02 N m s/rad; rod
                                   spin about its own axis: armature 1e-4, damping 1e-3

  Simulation: as today's ankle, 1 kHz, Newton, implicitfast, no contacts, stiff loops.
-->
<mujoco model="g1_ankle">
  <compiler angle="radian" autolimits="true"/>

  <option timestep="0.001" integrator="implicitfast" solver="Newton" iterations="100"
          tolerance="1e-10" ls_iterations="50">
    <flag contact="disable"/>
  </option>

  <!-- Looks only: no visual setting changes the dynamics. -->
  <visual>
    <global azimuth="-50" elevation="-12" offwidth="1920" offheight="1080"/>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.45 0.45 0.45" specular="0.1 0.1 0.1"/>
    <quality shadowsize="1024"/>
    <rgba haze="0.92 0.94 0.97 1"/>
  </visual>

  <asset>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.97 0.98 1" rgb2="0.82 0.86 0.92"
             width="64" height="64"/>
    <texture name="floor" type="2d" builtin="checker" rgb1="0.86 0.87 0.89"
             rgb2="0.78 0.79 0.82" width="256" height="256"/>
    <material name="floor" texture="floor" texrepeat="8 8"/>
    <material name="stand" rgba="0.42 0.44 0.48 1" specular="0.3" shininess="0.4"/>
    <material name="shank" rgba="0.20 0.21 0.24 1" specular="0.6" shininess="0.6"/>
    <material name="housing" rgba="0.55 0.56 0.60 1" specular="0.4" shininess="0.5"/>
    <material name="crank" rgba="0.93 0.50 0.08 1" specular="0.5" shininess="0.5"/>
    <material name="rod" rgba="0.10 0.62 0.55 1" specular="0.6" shininess="0.7"/>
    <material name="bracket" rgba="0.62 0.64 0.68 1" specular="0.5" shininess="0.5"/>
    <material name="foot" rgba="0.75 0.76 0.80 1" specular="0.3" shininess="0.3"/>
    <material name="tread" rgba="0.12 0.13 0.16 1" specular="0.1"/>
    <material name="marker" rgba="0.1 0.9 0.2 1" emission="1" specular="0"/>
  </asset>

  <default>
    <geom contype="0" conaffinity="0"/>
    <default class="crank">
      <geom type="capsule" size="0.008" material="crank"/>
      <joint type="hinge" axis="0 1 0" armature="0.02" damping="0.05"/>
    </default>
    <default class="rod">
      <geom type="capsule" size="0.005" material="rod"/>
      <joint type="ball" armature="0.0001" damping="0.001"/>
    </default>
    <default class="visual">
      <geom mass="0"/>
    </default>
    <default class="loop">
      <equality solref="0.002 1" solimp="0.9999 0.9999 0.001"/>
    </default>
  </default>

  <worldbody>
    <light name="key" pos="-0.4 0.6 1.0" dir="0.4 -0.6 -1.0" diffuse="0.55 0.55 0.55"
           castshadow="true"/>
    <light name="fill" pos="0.6 -0.4 0.5" dir="-0.6 0.4 -0.5" diffuse="0.2 0.2 0.22"
           castshadow="false"/>
    <geom name="floor" class="visual" type="plane" pos="0 0 -0.16" size="0.6 0.6 0.01"
          material="floor"/>
    <geom name="stand_base" class="visual" type="box" pos="0.04 -0.24 -0.15" size="0.14 0.05 0.01"
          material="stand"/>
    <geom name="stand_post" class="visual" type="capsule" fromto="0.04 -0.24 -0.14 0.04 -0.24 0.40"
          size="0.015" material="stand"/>
    <geom name="stand_arm" class="visual" type="capsule" fromto="0.04 -0.24 0.40 0.01 0 0.40"
          size="0.012" material="stand"/>
    <geom name="stand_clamp" class="visual" type="cylinder" fromto="0.01 0 0.34 0.01 0 0.42"
          size="0.028" material="stand"/>
    <body name="shank" pos="0 0 0">
      <geom name="shank_tube" type="capsule" fromto="0.01 0 0.03 0.01 0 0.36" size="0.022"
            mass="2.2" material="shank"/>
      <geom name="motor_housing_left" type="cylinder" pos="-0.005 0.025 0.22"
            zaxis="0 1 0" size="0.032 0.011" mass="0.45" material="housing"/>
      <geom name="motor_housing_right" type="cylinder" pos="-0.005 -0.025 0.22"
            zaxis="0 1 0" size="0.032 0.011" mass="0.45" material="housing"/>

      <body name="crank_left" pos="-0.005 0.025 0.22">
        <joint name="motor_left" class="crank"/>
        <geom name="crank_left" class="crank" fromto="0 0 0 -0.040 0 0" mass="0.12"/>
        <site name="crank_tip_left" pos="-0.040 0 0" size="0.006"/>
        <body name="rod_left" pos="-0.040 0 0">
          <joint name="rod_left_ball" class="rod"/>
          <geom name="rod_left" class="rod" fromto="0 0 0 0 0 -0.235" mass="0.08"/>
          <site name="rod_end_left" pos="0 0 -0.235" size="0.006"/>
        </body>
      </body>

      <body name="crank_right" pos="-0.005 -0.025 0.22">
        <joint name="motor_right" class="crank"/>
        <geom name="crank_right" class="crank" fromto="0 0 0 -0.040 0 0" mass="0.12"/>
        <site name="crank_tip_right" pos="-0.040 0 0" size="0.006"/>
        <body name="rod_right" pos="-0.040 0 0">
          <joint name="rod_right_ball" class="rod"/>
          <geom name="rod_right" class="rod" fromto="0 0 0 0 0 -0.235" mass="0.08"/>
          <site name="rod_end_right" pos="0 0 -0.235" size="0.006"/>
        </body>
      </body>

      <body name="foot" pos="0 0 0">
        <joint name="ankle_pitch" type="hinge" axis="0 1 0" range="-0.87267 0.5236"
               damping="0.02"/>
        <joint name="ankle_roll" type="hinge" axis="1 0 0" range="-0.2618 0.2618"
               damping="0.02"/>
        <geom name="ankle_bracket" type="box" pos="-0.025 0 -0.025" size="0.03 0.035 0.02"
              mass="0.15" material="bracket"/>
        <geom name="sole" type="box" pos="0.03 0 -0.055" size="0.1 0.045 0.012" mass="0.55"
              material="foot"/>
        <geom name="tread" class="visual" type="box" pos="0.03 0 -0.0705" size="0.098 0.043 0.0035"
              material="tread"/>
        <geom name="toe_marker" class="visual" type="sphere" pos="0.11 0 -0.035" size="0.008"
              material="marker"/>
        <site name="foot_ball_left" pos="-0.045 0.025 -0.015" size="0.006"/>
        <site name="foot_ball_right" pos="-0.045 -0.025 -0.015" size="0.006"/>
      </body>
    </body>
  </worldbody>

  <equality>
    <connect name="loop_left" class="loop" site1="rod_end_left" site2="foot_ball_left"/>
    <connect name="loop_right" class="loop" site1="rod_end_right" site2="foot_ball_right"/>
  </equality>

  <actuator>
    <motor name="motor_left" joint="motor_left" gear="1" ctrlrange="-50 50"/>
    <motor name="motor_right" joint="motor_right" gear="1" ctrlrange="-50 50"/>
  </actuator>

  <sensor>
    <!-- What a real robot measures: motor encoders. -->
    <jointpos name="motor_left_pos" joint="motor_left"/>
    <jointpos name="motor_right_pos" joint="motor_right"/>
    <jointvel name="motor_left_vel" joint="motor_left"/>
    <jointvel name="motor_right_vel" joint="motor_right"/>
    <!-- Ground truth for evaluation only: the passive joint angles. -->
    <jointpos name="ankle_pitch_pos" joint="ankle_pitch"/>
    <jointpos name="ankle_roll_pos" joint="ankle_roll"/>
    <jointvel name="ankle_pitch_vel" joint="ankle_pitch"/>
    <jointvel name="ankle_roll_vel" joint="ankle_roll"/>
  </sensor>
</mujoco>

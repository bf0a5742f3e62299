<mujoco model="dual_arm">
  <!-- vsdemo dual-arm SCARA robot (the paper's Table 1): a camera arm carrying a stereo head and an object arm carrying the plate.
       World: z up, metres, radians. Generated once by hand-run arithmetic; this file is data. -->
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="implicitfast">
    <flag contact="disable"/>
  </option>
  <visual>
    <!-- The headlight moves with whichever camera renders. Matte materials (specular 0) and
         this headlight keep the white plate unsaturated (gray about 200) and the robot darker. -->
    <headlight ambient="0.22 0.22 0.22" diffuse="0.58 0.58 0.58" specular="0 0 0"/>
    <quality offsamples="4" numslices="64"/>
    <global offwidth="640" offheight="480"/>
    <map znear="0.01"/>
  </visual>
  <asset>
    <material name="plate" rgba="1 1 1 1" specular="0" shininess="0" reflectance="0"/>
    <material name="mark" rgba="0 0 0 1" specular="0" shininess="0" reflectance="0"/>
    <!-- the post glows a little so its grazing-lit flanks never look as dark as a mark -->
    <material name="post" rgba="0.85 0.85 0.85 1" emission="0.35" specular="0" shininess="0" reflectance="0"/>
    <material name="dark" rgba="0.25 0.26 0.28 1" specular="0" shininess="0" reflectance="0"/>
    <material name="black" rgba="0.05 0.05 0.05 1" specular="0" shininess="0" reflectance="0"/>
    <material name="link" rgba="0.42 0.44 0.48 1" specular="0" shininess="0" reflectance="0"/>
    <material name="floor" rgba="0.16 0.17 0.18 1" specular="0" shininess="0" reflectance="0"/>
  </asset>

  <worldbody>
    <!-- Pinocchio's buildModelFromMJCF reads only the first top-level body and ignores its pos:
         the whole robot lives under 'robot', at the identity. -->
    <!-- Pinocchio 4.1 caveat: keep at most ONE jointless body between a joint and a site. -->
    <body name="robot">
      <geom name="beam" type="box" pos="0.95 0 0.05" size="1.15 0.12 0.05" material="dark"/>
      <geom name="cam_pedestal" type="cylinder" pos="0 0 0.39" size="0.09 0.36" material="dark"/>
      <geom name="obj_pedestal" type="cylinder" pos="1.9 0 0.39" size="0.09 0.36" material="dark"/>
      <!-- Camera arm (qpos 0:4): shoulder at the origin, reaching along +x.
           Table 1: 1st arm 180 deg (range centred on the nominal angle), 2nd arm 450 deg
           in the catalogue, which is not physical for one link: here +-150 deg (2.618 rad).
           Z 150 mm, R +-180 deg. Links 0.35 m and 0.26 m. -->

    <body name="cam_link1" pos="0 0 0.8" quat="1 0 0 0" gravcomp="1">
      <inertial pos="0.175 0 0" mass="6" diaginertia="0.01 0.07 0.07"/>
      <joint name="cam_j1" type="hinge" axis="0 0 1" range="-2.61799387799 0.523598775598" armature="0.2"/>
      <geom name="cam_link1" type="capsule" fromto="0 0 0  0.35 0 0" size="0.05" material="link"/>
      <body name="cam_link2" pos="0.35 0 0.06" gravcomp="1">
        <inertial pos="0.13 0 0" mass="4" diaginertia="0.006 0.03 0.03"/>
        <joint name="cam_j2" type="hinge" axis="0 0 1" range="-2.618 2.618" armature="0.1"/>
        <geom name="cam_link2" type="capsule" fromto="0 0 0  0.26 0 0" size="0.04" material="link"/>
        <body name="cam_shaft" pos="0.26 0 -0.06" gravcomp="1">
          <inertial pos="0 0 0" mass="1.0" diaginertia="0.01 0.01 0.0002"/>
          <joint name="cam_z" type="slide" axis="0 0 1" range="0 0.15" armature="1.0"/>
          <geom name="cam_shaft" type="cylinder" pos="0 0 -0.03" size="0.012 0.17" material="dark"/>
          <body name="cam_flange" pos="0 0 -0.2" gravcomp="1">
            <inertial pos="0 0 0" mass="0.3" diaginertia="0.0003 0.0003 0.0003"/>
            <joint name="cam_r" type="hinge" axis="0 0 1" range="-3.14159265359 3.14159265359" armature="0.02"/>
            <geom name="cam_flange" type="cylinder" size="0.03 0.008" material="dark"/>
            <!-- Stereo head on a bracket. Baseline 0.120 m, left camera at +y of the head; each camera
                 toed in by atan(0.06/1.0) so both optical axes cross 1.0 m ahead at camera height.
                 MuJoCo cameras look along -z with +y up; the *_cv sites sit at the same points in the
                 OpenCV convention (x right, y down, z forward): site_xmat = cam_xmat @ diag(1,-1,-1). -->
            <geom name="cam_bracket" type="box" pos="0.03 0 -0.045" quat="1 0 0 0" size="0.008 0.02 0.045" material="dark"/>
            <body name="cam_head" pos="0.05 0 -0.1" quat="1 0 0 0" gravcomp="1">
              <inertial pos="0 0 0" mass="1.2" diaginertia="0.003 0.0012 0.003"/>
              <geom name="cam_head_box" type="box" size="0.02 0.09 0.022" material="dark"/>
              <geom name="left_lens" type="cylinder" pos="0.013 0.06 0" quat="0.706789368459 0.0211846320137 0.706789368459 -0.0211846320137" size="0.012 0.01" material="black"/>
              <geom name="right_lens" type="cylinder" pos="0.013 -0.06 0" quat="0.706789368459 -0.0211846320137 0.706789368459 0.0211846320137" size="0.012 0.01" material="black"/>
              <camera name="left" pos="0.025 0.06 0" quat="-0.484795758354 -0.484795758354 0.514755352262 0.514755352262" fovy="26"/>
              <camera name="right" pos="0.025 -0.06 0" quat="0.514755352262 0.514755352262 -0.484795758354 -0.484795758354" fovy="26"/>
              <site name="left_cv" pos="0.025 0.06 0" quat="-0.484795758354 0.484795758354 -0.514755352262 0.514755352262" size="0.005" rgba="1 0 0 1" group="5"/>
              <site name="right_cv" pos="0.025 -0.06 0" quat="0.514755352262 -0.514755352262 0.484795758354 -0.484795758354" size="0.005" rgba="0 0 1 1" group="5"/>
            </body>
          </body>
        </body>
      </body>
    </body>
      <!-- Object arm (qpos 4:8): shoulder 1.9 m along the beam, turned to face the camera arm. -->

    <body name="obj_link1" pos="1.9 0 0.8" quat="0 0 0 1" gravcomp="1">
      <inertial pos="0.175 0 0" mass="6" diaginertia="0.01 0.07 0.07"/>
      <joint name="obj_j1" type="hinge" axis="0 0 1" range="-2.18166156499 0.959931088597" armature="0.2"/>
      <geom name="obj_link1" type="capsule" fromto="0 0 0  0.35 0 0" size="0.05" material="link"/>
      <body name="obj_link2" pos="0.35 0 0.06" gravcomp="1">
        <inertial pos="0.13 0 0" mass="4" diaginertia="0.006 0.03 0.03"/>
        <joint name="obj_j2" type="hinge" axis="0 0 1" range="-2.618 2.618" armature="0.1"/>
        <geom name="obj_link2" type="capsule" fromto="0 0 0  0.26 0 0" size="0.04" material="link"/>
        <body name="obj_shaft" pos="0.26 0 -0.06" gravcomp="1">
          <inertial pos="0 0 0" mass="1.0" diaginertia="0.01 0.01 0.0002"/>
          <joint name="obj_z" type="slide" axis="0 0 1" range="0 0.15" armature="1.0"/>
          <geom name="obj_shaft" type="cylinder" pos="0 0 -0.03" size="0.012 0.17" material="dark"/>
          <body name="obj_flange" pos="0 0 -0.2" gravcomp="1">
            <inertial pos="0 0 0" mass="0.3" diaginertia="0.0003 0.0003 0.0003"/>
            <joint name="obj_r" type="hinge" axis="0 0 1" range="-3.14159265359 3.14159265359" armature="0.02"/>
            <geom name="obj_flange" type="cylinder" size="0.03 0.008" material="dark"/>
            <!-- Plate bracket, behind the plate (hidden from the cameras). -->
            <geom name="plate_rod" type="box" pos="0.02 0 -0.05" size="0.008 0.015 0.05" material="dark"/>
            <geom name="plate_arm" type="box" pos="0.055 0 -0.10" size="0.035 0.015 0.008" material="dark"/>
            <!-- The plate frame: at the nominal pose x = world -y, y = world +z, z = world -x (toward the
                 camera). Its origin is the plate centre ON THE MARK PLANE: the front faces of the mark
                 discs lie at plate z = 0; the white surface is 0.2 mm behind them (little proud, so the
                 discs' black rims hardly show at an angle and do not bias the centroids). -->
            <body name="plate" pos="0.1 0 -0.1" quat="0.5 0.5 0.5 0.5" gravcomp="1">
              <!-- Table 1's payload: the plate with its fixture weighs the rated 2.5 kg. -->
              <inertial pos="0 0 -0.0027" mass="2.5" diaginertia="0.014 0.014 0.028"/>
              <site name="plate" pos="0 0 0" size="0.004" rgba="0 1 0 1" group="5"/>
              <geom name="plate" type="box" pos="0 0 -0.0027" size="0.13 0.13 0.0025" material="plate"/>
              <!-- Marks: the front-face centre of each disc equals vsdemo.marks.plate_marks(n) and its
                   radius equals mark_radii(n) (computed once, written here). Disc centres are 0.15 mm
                   behind the face (0.3 mm thick). Triangle: group 3. Square (shared by the 5-mark plate): group 4.
                   Centre mark and its 60 mm post: group 5. -->
              <geom name="mark3_0" type="cylinder" pos="0.0692820323028 0 -0.00015" size="0.008 0.00015" material="mark" group="3"/>
              <geom name="mark3_1" type="cylinder" pos="-0.0346410161514 0.06 -0.00015" size="0.0115 0.00015" material="mark" group="3"/>
              <geom name="mark3_2" type="cylinder" pos="-0.0346410161514 -0.06 -0.00015" size="0.016 0.00015" material="mark" group="3"/>
              <geom name="mark4_0" type="cylinder" pos="0.06 0.06 -0.00015" size="0.007 0.00015" material="mark" group="4"/>
              <geom name="mark4_1" type="cylinder" pos="-0.06 0.06 -0.00015" size="0.0095 0.00015" material="mark" group="4"/>
              <geom name="mark4_2" type="cylinder" pos="-0.06 -0.06 -0.00015" size="0.0155 0.00015" material="mark" group="4"/>
              <geom name="mark4_3" type="cylinder" pos="0.06 -0.06 -0.00015" size="0.019 0.00015" material="mark" group="4"/>
              <geom name="mark5_4" type="cylinder" pos="0 0 0.05985" size="0.012 0.00015" material="mark" group="5"/>
              <geom name="mark5_post" type="cylinder" pos="0 0 0.02975" size="0.004 0.02995" material="post" group="5"/>
            </body>
          </body>
        </body>
      </body>
    </body>
    </body>
    <geom name="floor" type="plane" size="4 4 0.1" material="floor"/>
  </worldbody>
  <actuator>
    <!-- Position servos at 1 kHz; kp = M_ii * (200 rad/s)^2 at the nominal pose, kv critically
         damped. The plant adds velocity feed-forward (kv/kp * qdot_ref) to the reference. -->
    <position name="cam_j1" joint="cam_j1" kp="44927.9" kv="449.279" ctrlrange="-2.61799387799 0.523598775598"/>
    <position name="cam_j2" joint="cam_j2" kp="15540.7" kv="155.407" ctrlrange="-2.618 2.618"/>
    <position name="cam_z" joint="cam_z" kp="140000" kv="1400" ctrlrange="0 0.15"/>
    <position name="cam_r" joint="cam_r" kp="1052" kv="10.52" ctrlrange="-3.14159265359 3.14159265359"/>
    <position name="obj_j1" joint="obj_j1" kp="56545.7" kv="565.457" ctrlrange="-2.18166156499 0.959931088597"/>
    <position name="obj_j2" joint="obj_j2" kp="13680.9" kv="136.809" ctrlrange="-2.618 2.618"/>
    <position name="obj_z" joint="obj_z" kp="112000" kv="1120" ctrlrange="0 0.15"/>
    <position name="obj_r" joint="obj_r" kp="1113.35" kv="11.1335" ctrlrange="-3.14159265359 3.14159265359"/>
  </actuator>
  <keyframe>
    <key name="nominal" qpos="-1.01715435564 2.13105745765 0.01 -1.05397494688 -0.649017945068 1.59937164406 0.01 -0.950353698996" ctrl="-1.01715435564 2.13105745765 0.01 -1.05397494688 -0.649017945068 1.59937164406 0.01 -0.950353698996"/>
  </keyframe>
</mujoco>

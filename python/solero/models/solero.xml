<!--
  SOLERO: the six-wheeled EPFL rover on the Shrimp chassis (paper Sect. 2), rover only.

  No floor and no terrain: solero.sim adds terrain geoms with mujoco.MjSpec (contype="1"
  conaffinity="2" priority="1") and writes the wheel and terrain friction at run time.

  Sources named in the comments:
    MODELLING  = MODELLING.md, the project's modelling notes: facts gathered from public sources
                 for this model (kept with the design documents, not shipped in the package)
    Shrimp III = the Webots asset of BlueBotics' Shrimp III (cyberbotics/webots,
                 projects/robots/bluebotics/shrimp/protos/Shrimp.proto), z up, x forward, ground
                 at z = 0; MODELLING quotes its numbers
    paper      = the SOLERO paper, Sect. 2 and Fig. 1 (six motorised wheels, parallel bogies,
                 sprung front fork with angle sensors, steered front and rear wheels, tiltable
                 stereo head, IMU)
    assumed    = a choice made here, with no source
    derived    = computed here from the sourced numbers (the computation is stated)

  Frames: world z up, x forward, ground at z = 0 at the nominal pose. The chassis frame (x forward,
  y left, z up) has its origin at the rover centre O, the midpoint of the two bogie (upper-beam)
  pivots, MODELLING point (0, 0, 0.2195). Every child is placed at its MODELLING coordinates minus
  (0, 0, 0.2195); "M(x, y, z)" below means MODELLING / Shrimp III coordinates. Units SI, angles
  in radians (camera fovy is in degrees, as MJCF always has it). All body frames are parallel to
  the chassis frame at the nominal pose, so every joint angle is 0 there.

  Wheel order used everywhere: front, front_left, front_right, rear_left, rear_right, rear
  (front_left = the front wheel of the left bogie).

  Collision: every rover geom that can touch terrain has contype="2" conaffinity="1", so rover
  parts never collide with each other (2&1 = 0) and only meet terrain (contype 1, conaffinity 2).
  Visual-only geoms have contype = conaffinity = 0 (group 1).
  Colours (rgba) and site sizes are cosmetic (assumed).

  Closed loops (MODELLING, MuJoCo advice): each bogie parallelogram is closed by joint equalities
  that keep its carriers parallel to the chassis (carrier angle = -beam angle); the lower beam is
  not a body, so the parallelogram is not closed twice. The front-fork four-bar is closed by one
  connect equality between the lower link's end and the coupler's lower pin.
-->
<mujoco model="solero">
  <compiler angle="radian" autolimits="true"/>

  <!-- Newton, elliptic cone, impratio 10, implicitfast: MODELLING (MuJoCo advice) and the brief.
       timestep 0.005 s (issue #18, measured in NOTES-simspeed.md): a step costs the same at any
       length (on rocks ~100 us, 60 % of it the wheels' heightfield collisions), so the step sets
       the simulator's speed. 0.005 is the longest the sensor rates allow (the 100 Hz IMU needs a
       whole number of steps per sample; 0.004 is not) and the checks hold at it: slip floor, six-
       wheel contact, climbing ladders and the loop errors (softer: the equalities' solref is
       twice the step, below). Before: 0.002 (the larger of 0.002 and 0.001). No
       noslip_iterations: slip is what is measured. iterations / ls_iterations: assumed (headroom
       for the Newton solver, which takes 2-3). -->
  <option timestep="0.005" integrator="implicitfast" solver="Newton" cone="elliptic"
          impratio="10" iterations="100" ls_iterations="50"/>

  <visual>
    <global offwidth="1280" offheight="960"/>  <!-- brief: offscreen images up to 1280x960 -->
    <quality shadowsize="0"/>                  <!-- shadows off (assumed, for CPU rendering) -->
  </visual>

  <default>
    <default class="rover">
      <!-- passive bearings: small viscous damping and armature (assumed; the armature keeps the
           light links well conditioned under the equality constraints) -->
      <joint type="hinge" damping="0.02" armature="0.0005"/>
      <!-- visual-only geoms by default (no mass: every body has an explicit inertial) -->
      <geom contype="0" conaffinity="0" group="1" density="0" rgba="0.19 0.69 1 1"/>
      <site group="3" size="0.005"/>

      <default class="collide">
        <!-- contype 2 / conaffinity 1: touches terrain only (brief); friction is a default
             (assumed), the simulator sets wheel and terrain friction -->
        <geom contype="2" conaffinity="1" group="0" condim="3" friction="0.8 0.005 0.0001"/>
      </default>

      <default class="wheel">
        <!-- cylinder radius 0.058 (Shrimp III: diameter 116 mm), half-height 0.0205 (Shrimp III:
             width 0.041); condim 3 (MODELLING). Friction 0.8 is only a default (brief: the
             simulator writes geom_friction of wheels and terrain at run time). The cylinder axis
             (geom z) is turned onto the wheel body's +y, the axle. -->
        <geom type="cylinder" size="0.058 0.0205" zaxis="0 1 0" contype="2" conaffinity="1"
              group="0" condim="3" friction="0.8 0.005 0.0001" rgba="0.1 0.1 0.1 1"/>
        <!-- wheel hinge about the body's +y: a positive angle (and a positive torque) rolls the
             wheel forward (+x). armature 0.001 kg m^2: reflected rotor inertia through the 86:1
             gearbox (ratio: Shrimp III; rotor inertia ~1.4e-7 kg m^2 assumed). damping 0.001
             N m s/rad assumed. -->
        <joint type="hinge" axis="0 1 0" damping="0.001" armature="0.001"/>
      </default>

      <default class="steer">
        <!-- steering hinge, vertical (Shrimp III). Range +-1.05 rad: assumed, just outside the
             actuator's +-1.0 rad command range (the Shrimp III motors allow +-1.5708). Damping and
             armature assumed. -->
        <joint type="hinge" axis="0 0 1" range="-1.05 1.05" damping="0.1" armature="0.001"/>
      </default>
    </default>
  </default>

  <worldbody>
    <!-- chassis at O = M(0, 0, 0.2195): the wheels touch z = 0 at the nominal pose -->
    <!-- Total rover mass 7.387 kg (derived: the sum of the inertials below; link, carrier and
         yoke masses are the Shrimp III ones, so it is heavier than "about 6.3 kg" quoted for
         the Shrimp III by the 4.0 kg chassis and the 0.3 kg stereo head). -->
    <body name="chassis" pos="0 0 0.2195" childclass="rover">
      <freejoint name="root"/>
      <!-- 4.0 kg (brief): Shrimp III body 3.322 kg, CoM M(-0.03604, 0, 0.13785), inertia about
           its CoM (0.02610, 0.02885, 0.03422, Ixz -0.00196); plus 0.678 kg of SOLERO sensors,
           computers and batteries (paper Fig. 1; mass and placement assumed) as a 0.30 x 0.25 x
           0.04 m slab centred at M(0, 0, 0.23). Combined (derived): CoM M(-0.0299, 0, 0.1535),
           inertia about it below. -->
      <inertial pos="-0.0299 0 -0.0660" mass="4.0"
                fullinertia="0.03451 0.03954 0.04357 0 -0.00383 0"/>

      <!-- collision box of the body: x from -0.165 to 0.102, y +-0.125, z from M 0.132 (the
           Shrimp III body outline and bounding boxes) to M 0.25 (assumed: SOLERO's electronics
           deck above the Shrimp III top plate at 0.227) -->
      <geom name="geom_chassis" class="collide" type="box" pos="-0.0315 0 -0.0285"
            size="0.1335 0.125 0.059" rgba="0.19 0.69 1 1"/>
      <!-- rear wheel's steering motor block and strut (Shrimp III body bounding boxes:
           0.04 x 0.024 x 0.062 at M(-0.236, 0, 0.165); 0.015 x 0.02 x 0.102 at M(-0.186, 0,
           0.1755) pitched 0.478 rad) -->
      <geom name="geom_chassis_rear_motor" class="collide" type="box" pos="-0.236 0 -0.0545"
            size="0.02 0.012 0.031"/>
      <geom name="geom_chassis_rear_strut" class="collide" type="box" pos="-0.186 0 -0.044"
            size="0.0075 0.01 0.051" euler="0 0.478 0"/>
      <!-- visual: solar panel on top (paper Fig. 1; size assumed), bogie and fork pivot shafts
           (Shrimp III: at y = +-0.14 and at M x 0.053 / 0.072) -->
      <geom type="box" pos="-0.03 0 0.034" size="0.2 0.14 0.003" rgba="0.1 0.15 0.4 1"/>
      <geom type="cylinder" size="0.005 0.019" pos="0 0.14 0" zaxis="0 1 0" rgba="0.1 0.1 0.1 1"/>
      <geom type="cylinder" size="0.005 0.019" pos="0 -0.14 0" zaxis="0 1 0" rgba="0.1 0.1 0.1 1"/>
      <geom type="cylinder" size="0.005 0.019" pos="0 0.14 -0.05" zaxis="0 1 0"
            rgba="0.1 0.1 0.1 1"/>
      <geom type="cylinder" size="0.005 0.019" pos="0 -0.14 -0.05" zaxis="0 1 0"
            rgba="0.1 0.1 0.1 1"/>
      <!-- visual: stereo head mast from the deck (M z 0.25) up to the head (assumed) -->
      <geom type="cylinder" size="0.008 0.055" pos="0.12 0 0.0855" rgba="0.3 0.3 0.3 1"/>

      <!-- O: the rover centre (brief); ground truth sensors read this site -->
      <site name="O" pos="0 0 0"/>
      <!-- IMU near the chassis centre of mass (assumed location; paper Fig. 1 k) -->
      <site name="imu" pos="-0.03 0 -0.066" size="0.01"/>

      <!-- ============ left bogie: upper beam pivoting about y at M(0, 0.1465, 0.2195) ============ -->
      <body name="bogie_left" pos="0 0.1465 0">
        <!-- stops +-1.35566 rad (+-77.7 deg, Shrimp III) -->
        <joint name="bogie_left" axis="0 1 0" range="-1.35566 1.35566"/>
        <!-- upper + lower beam lumped (the lower beam, not a body here, turns by the same angle
             about its own pivot, so its inertia about y adds exactly): 2 x 0.05737 kg, 2 x the
             Shrimp III beam inertia (1.544e-5, 1.157e-4, 1.157e-4) -->
        <inertial pos="0 0 0" mass="0.11474" diaginertia="3.09e-5 2.31e-4 2.31e-4"/>
        <!-- beam 0.183 x 0.015 x 0.015 (Shrimp III), ends at x = +-0.089 (link 0.178 m) -->
        <geom class="collide" type="box" size="0.0915 0.0075 0.0075"/>
        <!-- wheel carriers hinged to the beam ends, kept vertical by the parallel_* equalities -->
        <body name="carrier_front_left" pos="0.089 0 0">
          <!-- range = the beam's stops (Shrimp III), since the carrier angle is -beam angle -->
          <joint name="carrier_front_left" axis="0 1 0" range="-1.35566 1.35566"/>
          <!-- Shrimp III "bogie vertical": 0.23263 kg, CoM at M z 0.09 (0.1295 below the hinge),
               inertia (9.933e-4, 9.661e-4, 3.863e-5, Iyz +3.566e-5 on the left side) -->
          <inertial pos="0 0 -0.1295" mass="0.23263"
                    fullinertia="9.933e-4 9.661e-4 3.863e-5 0 0 3.566e-5"/>
          <!-- vertical plate 0.015 x 0.02 x 0.16 centred at M z 0.147 and the axle stub r 0.0125,
               0.04 long, 0.0165 outboard at axle height (Shrimp III bounding objects); they
               collide so that they cannot pass through obstacle edges (MODELLING) -->
          <geom class="collide" type="box" pos="0 0 -0.0725" size="0.0075 0.01 0.08"/>
          <geom class="collide" type="cylinder" size="0.0125 0.02" pos="0 0.0165 -0.1615"
                zaxis="0 1 0"/>
          <!-- wheel centre M(0.089, 0.182, 0.058) (Shrimp III): 0.182 - 0.1465 = 0.0355
               outboard and 0.2195 - 0.058 = 0.1615 below the hinge. The site sits on the
               carrier, so its frame does not spin with the wheel. -->
          <site name="wheel_centre_front_left" pos="0 0.0355 -0.1615"/>
          <body name="wheel_front_left" pos="0 0.0355 -0.1615">
            <joint name="wheel_front_left" class="wheel"/>
            <!-- 0.222 kg (Shrimp III); inertia of a solid cylinder r 0.058, width 0.041 (derived) -->
            <inertial pos="0 0 0" mass="0.222" diaginertia="2.178e-4 3.734e-4 2.178e-4"/>
            <geom name="geom_wheel_front_left" class="wheel"/>
          </body>
        </body>
        <body name="carrier_rear_left" pos="-0.089 0 0">
          <joint name="carrier_rear_left" axis="0 1 0" range="-1.35566 1.35566"/>
          <inertial pos="0 0 -0.1295" mass="0.23263"
                    fullinertia="9.933e-4 9.661e-4 3.863e-5 0 0 3.566e-5"/>
          <geom class="collide" type="box" pos="0 0 -0.0725" size="0.0075 0.01 0.08"/>
          <geom class="collide" type="cylinder" size="0.0125 0.02" pos="0 0.0165 -0.1615"
                zaxis="0 1 0"/>
          <!-- wheel centre M(-0.089, 0.182, 0.058) (Shrimp III) -->
          <site name="wheel_centre_rear_left" pos="0 0.0355 -0.1615"/>
          <body name="wheel_rear_left" pos="0 0.0355 -0.1615">
            <joint name="wheel_rear_left" class="wheel"/>
            <inertial pos="0 0 0" mass="0.222" diaginertia="2.178e-4 3.734e-4 2.178e-4"/>
            <geom name="geom_wheel_rear_left" class="wheel"/>
          </body>
        </body>
      </body>

      <!-- ============ right bogie: mirror image about y = 0 (Shrimp III) ============ -->
      <body name="bogie_right" pos="0 -0.1465 0">
        <joint name="bogie_right" axis="0 1 0" range="-1.35566 1.35566"/>
        <inertial pos="0 0 0" mass="0.11474" diaginertia="3.09e-5 2.31e-4 2.31e-4"/>
        <geom class="collide" type="box" size="0.0915 0.0075 0.0075"/>
        <body name="carrier_front_right" pos="0.089 0 0">
          <joint name="carrier_front_right" axis="0 1 0" range="-1.35566 1.35566"/>
          <!-- Shrimp III: Iyz -3.566e-5 on the right side -->
          <inertial pos="0 0 -0.1295" mass="0.23263"
                    fullinertia="9.933e-4 9.661e-4 3.863e-5 0 0 -3.566e-5"/>
          <geom class="collide" type="box" pos="0 0 -0.0725" size="0.0075 0.01 0.08"/>
          <geom class="collide" type="cylinder" size="0.0125 0.02" pos="0 -0.0165 -0.1615"
                zaxis="0 1 0"/>
          <!-- wheel centre M(0.089, -0.182, 0.058) (Shrimp III) -->
          <site name="wheel_centre_front_right" pos="0 -0.0355 -0.1615"/>
          <body name="wheel_front_right" pos="0 -0.0355 -0.1615">
            <joint name="wheel_front_right" class="wheel"/>
            <inertial pos="0 0 0" mass="0.222" diaginertia="2.178e-4 3.734e-4 2.178e-4"/>
            <geom name="geom_wheel_front_right" class="wheel"/>
          </body>
        </body>
        <body name="carrier_rear_right" pos="-0.089 0 0">
          <joint name="carrier_rear_right" axis="0 1 0" range="-1.35566 1.35566"/>
          <inertial pos="0 0 -0.1295" mass="0.23263"
                    fullinertia="9.933e-4 9.661e-4 3.863e-5 0 0 -3.566e-5"/>
          <geom class="collide" type="box" pos="0 0 -0.0725" size="0.0075 0.01 0.08"/>
          <geom class="collide" type="cylinder" size="0.0125 0.02" pos="0 -0.0165 -0.1615"
                zaxis="0 1 0"/>
          <!-- wheel centre M(-0.089, -0.182, 0.058) (Shrimp III) -->
          <site name="wheel_centre_rear_right" pos="0 -0.0355 -0.1615"/>
          <body name="wheel_rear_right" pos="0 -0.0355 -0.1615">
            <joint name="wheel_rear_right" class="wheel"/>
            <inertial pos="0 0 0" mass="0.222" diaginertia="2.178e-4 3.734e-4 2.178e-4"/>
            <geom name="geom_wheel_rear_right" class="wheel"/>
          </body>
        </body>
      </body>

      <!-- ============ front fork: four-bar of an upper and a lower link and the coupler ============
           Link lengths (MODELLING / Shrimp III): upper 0.1085 from pivot M(0.053, 0, 0.2195),
           lower 0.1219 from pivot M(0.072, 0, 0.1695), pins 0.0715 apart. Nominal pose (derived):
           the Shrimp III asset's link angles, i.e. the upper link rising 0.46965 rad (26.91 deg)
           to the upper pin B = M(0.149752, 0, 0.268604), and the lower pin D at the intersection of
           |D - lower pivot| = 0.1219 and |D - B| = 0.0715 on the asset's branch:
           D = M(0.187666, 0, 0.207984) (lower link rising 18.40 deg, as in the asset).
           The links' lines then meet at M(-0.269, 0, 0.056): the fork's virtual centre lies far
           behind the front wheel (MODELLING) and at axle height, so the wheel centre moves almost
           vertically and horizontal forces at the axle give no moment on the fork. (A horizontal
           upper link would put that centre at M z 0.22, where a push against a step edge pulls the
           front wheel down.) The steering axis, M(0.271, 0, 0.138), is on the coupler. -->
      <body name="fork_upper" pos="0.053 0 0">
        <!-- upper link hinge about y. Positive angle = link end down = front wheel down relative
             to the chassis. Wheel travel (derived from this four-bar, the loop closed at each
             angle): 0.158 m up at -1.50 rad, 0.139 at -1.32, 0.054 m down at +0.42, 0.067 at +0.52.
             Stops, both assumed (issue #16, measured in NOTES-sim.md):
             -1.50 rad up (Shrimp III maxStop 1.32 about -y, wheel 0.139 m up). At 1.32 the front
             wheel of a rover climbing a 17.4 cm (1.5 wheel diameter) step stops on the edge's
             corner with its centre 2.4 cm above it; the fork is then rigid on its stop, the body
             lifts off the bogies (2 N on each wheel) and nothing pushes: SOLERO's claimed 2-diameter
             climbing needs more travel than the asset's stop, 1.50 gives 2.1 cm more.
             +0.42 rad down (before the four-bar's dead point near +0.69 rad; the asset's -1.93 is
             past it). When the rear wheel meets a face above its axle it can rise only by the
             face's friction, which its own motor must supply: torque >= R x its load, 0.754 N m /
             0.058 m = 13.0 N. Its load is the body's lever about the bogie pivots, and the front
             wheel's load presses the rear down through it (x 1.5 at the pitch of a 6 cm step). With
             the stop at 0.52 the fork still presses the front wheel down on a 6 cm step (13-17 N on
             the rear: stalled); at 0.42 the front wheel hangs on its stop while the rear wheel
             climbs, and 6-17.4 cm steps are climbed with every controller. -->
        <joint name="fork_upper" axis="0 1 0" range="-1.50 0.42"/>
        <!-- Shrimp III upper link 0.03806 kg + its spring half 0.02 kg, CoM M(0.1088, 0, 0.2311);
             inertia of a 0.1085 x 0.015 x 0.015 bar along the link (derived) -->
        <inertial pos="0.0558 0 0.0116" euler="0 -0.46965 0" mass="0.058"
                  diaginertia="2.2e-6 5.8e-5 5.8e-5"/>
        <!-- link 0.115 x 0.015 x 0.015 (Shrimp III) from the pivot to the upper pin -->
        <geom class="collide" type="capsule" fromto="0 0 0 0.096752 0 0.049104" size="0.0075"/>
        <!-- upper end of the fork spring: the Shrimp III "upper springs" hinge, 0.015 beyond the
             link's centre, at M(0.11498, 0, 0.25095) -->
        <site name="fork_spring_upper" pos="0.061975 0 0.031454"/>
        <!-- the coupler ("fork"), hinged at the upper pin B -->
        <body name="fork" pos="0.096752 0 0.049104">
          <!-- coupler hinge at the upper pin. Range (assumed) wider than the angles that the upper
               link's stops allow (-0.33 .. +0.89 rad), so that only those stops act. -->
          <joint name="fork_coupler" axis="0 1 0" range="-0.7 1.1"/>
          <!-- Shrimp III "front fork": 0.1159 kg, CoM M(0.221, 0, 0.168), inertia
               (1.826e-4, 3.500e-4, 1.769e-4, Ixz 1.192e-4) -->
          <inertial pos="0.071248 0 -0.100604" mass="0.1159"
                    fullinertia="1.826e-4 3.500e-4 1.769e-4 0 1.192e-4 0"/>
          <!-- coupler bar 0.175 x 0.02 x 0.015 pitched 1.04845 rad and steering head block
               0.04 x 0.024 x 0.062 (Shrimp III bounding objects), relative to B -->
          <geom class="collide" type="box" pos="0.039948 0 -0.069304" euler="0 1.04845 0"
                size="0.0875 0.01 0.0075"/>
          <geom class="collide" type="box" pos="0.106248 0 -0.103604" size="0.02 0.012 0.031"/>
          <!-- lower pin D - B = (0.037913, -0.060620), |D - B| = 0.0715 -->
          <site name="fork_pin_lower" pos="0.037913 0 -0.060620"/>
          <!-- steering axis vertical at M(0.271, 0, 0.138) (Shrimp III): S - B -->
          <body name="steer_front" pos="0.121248 0 -0.130604">
            <joint name="steer_front" class="steer"/>
            <!-- Shrimp III "rotational support" (single-sided yoke with the steering motor):
                 0.178 kg, CoM (0, 0.015, -0.06), inertia (1.392e-4, 1.176e-4, 2.893e-5,
                 Iyz 1.087e-5) -->
            <inertial pos="0 0.015 -0.06" mass="0.178"
                      fullinertia="1.392e-4 1.176e-4 2.893e-5 0 0 1.087e-5"/>
            <!-- yoke plate 0.01 x 0.039 x 0.075 and axle r 0.0125 (Shrimp III bounding objects) -->
            <geom class="collide" type="box" pos="0 0.013 -0.0425" size="0.005 0.0195 0.0375"/>
            <geom class="collide" type="cylinder" size="0.0125 0.02" pos="0 0.02 -0.08"
                  zaxis="0 1 0"/>
            <!-- front wheel centre 0.08 below the steering axis point (Shrimp III):
                 M(0.271, 0, 0.058) -->
            <site name="wheel_centre_front" pos="0 0 -0.08"/>
            <body name="wheel_front" pos="0 0 -0.08">
              <joint name="wheel_front" class="wheel"/>
              <inertial pos="0 0 0" mass="0.222" diaginertia="2.178e-4 3.734e-4 2.178e-4"/>
              <geom name="geom_wheel_front" class="wheel"/>
            </body>
          </body>
        </body>
      </body>
      <body name="fork_lower" pos="0.072 0 -0.05">
        <!-- lower link hinge about y at M(0.072, 0, 0.1695) (Shrimp III). Range (assumed) wider
             than the angles the upper link's stops allow (-1.21 .. +0.39 rad), so that only those
             stops act. -->
        <joint name="fork_lower" axis="0 1 0" range="-1.35 0.6"/>
        <!-- Shrimp III lower link 0.04492 kg + its spring half 0.02 kg, CoM at the link's centre
             M(0.1288, 0, 0.1888); inertia of a 0.1219 x 0.015 x 0.015 bar (derived) -->
        <inertial pos="0.0568 0 0.0193" euler="0 -0.32120 0" mass="0.065"
                  diaginertia="2.4e-6 8.2e-5 8.2e-5"/>
        <!-- link 0.13 x 0.015 x 0.015 (Shrimp III) from the pivot to D -->
        <geom class="collide" type="capsule" fromto="0 0 0 0.115666 0 0.038484" size="0.0075"/>
        <!-- lower link end D - lower pivot = (0.115666, 0.038484), length 0.1219 -->
        <site name="fork_lower_pin" pos="0.115666 0 0.038484"/>
        <!-- lower end of the fork spring: the Shrimp III "lower springs" hinge at
             M(0.15649, 0, 0.20042) -->
        <site name="fork_spring_lower" pos="0.084494 0 0.030919"/>
      </body>

      <!-- ============ rear wheel: steered about a vertical axis on the chassis ============
           axis at M(-0.252, 0, 0.138), axle 0.08 below it (Shrimp III "back wheel hinge") -->
      <body name="steer_rear" pos="-0.252 0 -0.0815">
        <joint name="steer_rear" class="steer"/>
        <!-- Shrimp III "rotational support", as at the front -->
        <inertial pos="0 0.015 -0.06" mass="0.178"
                  fullinertia="1.392e-4 1.176e-4 2.893e-5 0 0 1.087e-5"/>
        <geom class="collide" type="box" pos="0 0.013 -0.0425" size="0.005 0.0195 0.0375"/>
        <geom class="collide" type="cylinder" size="0.0125 0.02" pos="0 0.02 -0.08"
              zaxis="0 1 0"/>
        <!-- rear wheel centre M(-0.252, 0, 0.058) (Shrimp III) -->
        <site name="wheel_centre_rear" pos="0 0 -0.08"/>
        <body name="wheel_rear" pos="0 0 -0.08">
          <joint name="wheel_rear" class="wheel"/>
          <inertial pos="0 0 0" mass="0.222" diaginertia="2.178e-4 3.734e-4 2.178e-4"/>
          <geom name="geom_wheel_rear" class="wheel"/>
        </body>
      </body>

      <!-- ============ stereo head (paper Fig. 1 e: orientable about the tilt axis) ============
           at M(0.12, 0, 0.36) (assumed: on a mast, above the fork's upper link and coupler at full
           upward travel, which reach M z 0.33); the body is pitched down by 0.4363 rad (25 deg,
           brief, assumed) so that camera_tilt = 0 is the nominal downward look. -->
      <body name="stereo_head" pos="0.12 0 0.1405" euler="0 0.4363 0">
        <!-- tilt about y; positive = looking further down. Range +-0.8 rad assumed. -->
        <joint name="camera_tilt" axis="0 1 0" range="-0.8 0.8" damping="0.05"/>
        <!-- 0.3 kg (brief, assumed); inertia of a 0.05 x 0.16 x 0.05 m block (derived) -->
        <inertial pos="0 0 0" mass="0.3" diaginertia="7.0e-4 1.25e-4 7.0e-4"/>
        <geom type="box" size="0.025 0.08 0.025" rgba="0.25 0.25 0.25 1"/>
        <!-- baseline 0.10 m (brief, assumed), fovy 45 deg (brief, assumed). Looking along the
             head's +x with image up = +z: MuJoCo cameras look along their -z, hence
             xyaxes="0 -1 0 0 0 1". Both on the head's front face, 0.026 ahead of its tilt axis
             (assumed). -->
        <camera name="cam_left" pos="0.026 0.05 0" xyaxes="0 -1 0 0 0 1" fovy="45"/>
        <camera name="cam_right" pos="0.026 -0.05 0" xyaxes="0 -1 0 0 0 1" fovy="45"/>
      </body>
    </body>
  </worldbody>

  <tendon>
    <!-- fork spring between the upper and lower links: stiffness 4905 N/m (Shrimp III slider
         spring, whose rest length is the nominal pose). Length at the nominal pose 0.06540 m
         (derived); it shortens as the front wheel rises, by ~0.074 m per m of wheel travel.
         Rest length 0.0800 m (tuned here): preloaded by 14.6 mm (72 N) so that the front wheel
         carries 15 % of the weight at rest on flat ground (measured; with the rest length at the
         nominal pose it carries 7.6 %, cf. MODELLING ~9 %). Less preload helps the front wheel up
         a step, more helps it hold the ground; 12.5 % .. 17.7 % for 0.075 .. 0.085 m. The front
         wheel's load also presses the rear wheel down (the body's lever about the bogie pivots):
         the rear carries 18.2 % here, 10 % with no preload (measured; see fork_upper's stops).
         damping 5 N s/m assumed. -->
    <spatial name="fork_spring" stiffness="4905" springlength="0.0800" damping="5">
      <site site="fork_spring_upper"/>
      <site site="fork_spring_lower"/>
    </spatial>
  </tendon>

  <equality>
    <!-- Bogie parallelograms: carrier hinge angle = -beam angle (MODELLING), i.e.
         q_carrier = 0 + (-1) q_beam. solref time constant 0.01 s = 2 x timestep (MODELLING:
         small but at least twice the timestep; MuJoCo's refsafe would raise a smaller one to
         that); solimp stiff (assumed). -->
    <joint name="parallel_front_left" joint1="carrier_front_left" joint2="bogie_left"
           polycoef="0 -1 0 0 0" solref="0.01 1" solimp="0.95 0.99 0.001"/>
    <joint name="parallel_rear_left" joint1="carrier_rear_left" joint2="bogie_left"
           polycoef="0 -1 0 0 0" solref="0.01 1" solimp="0.95 0.99 0.001"/>
    <joint name="parallel_front_right" joint1="carrier_front_right" joint2="bogie_right"
           polycoef="0 -1 0 0 0" solref="0.01 1" solimp="0.95 0.99 0.001"/>
    <joint name="parallel_rear_right" joint1="carrier_rear_right" joint2="bogie_right"
           polycoef="0 -1 0 0 0" solref="0.01 1" solimp="0.95 0.99 0.001"/>
    <!-- Fork four-bar: lower link end = coupler lower pin (one connect, MODELLING); same solref
         and solimp as above (assumed) -->
    <connect name="fork_loop" site1="fork_lower_pin" site2="fork_pin_lower"
             solref="0.01 1" solimp="0.95 0.99 0.001"/>
  </equality>

  <actuator>
    <!-- wheel motors: torque at the wheel, gear 1, +-0.754 N m (Shrimp III maxTorque) -->
    <motor name="drive_front" joint="wheel_front" gear="1" ctrlrange="-0.754 0.754"/>
    <motor name="drive_front_left" joint="wheel_front_left" gear="1" ctrlrange="-0.754 0.754"/>
    <motor name="drive_front_right" joint="wheel_front_right" gear="1" ctrlrange="-0.754 0.754"/>
    <motor name="drive_rear_left" joint="wheel_rear_left" gear="1" ctrlrange="-0.754 0.754"/>
    <motor name="drive_rear_right" joint="wheel_rear_right" gear="1" ctrlrange="-0.754 0.754"/>
    <motor name="drive_rear" joint="wheel_rear" gear="1" ctrlrange="-0.754 0.754"/>
    <!-- steering servos (paper Fig. 1 a): kp 10 N m/rad, kv 0.3 N m s/rad, torque +-2 N m
         (assumed); command +-1.0 rad (brief) -->
    <position name="steer_front" joint="steer_front" kp="10" kv="0.3" ctrlrange="-1.0 1.0"
              forcerange="-2 2"/>
    <position name="steer_rear" joint="steer_rear" kp="10" kv="0.3" ctrlrange="-1.0 1.0"
              forcerange="-2 2"/>
    <!-- stereo head tilt servo: kp 5 N m/rad, kv 0.1 N m s/rad, torque +-2 N m (assumed);
         command within the joint range -->
    <position name="camera_tilt" joint="camera_tilt" kp="5" kv="0.1" ctrlrange="-0.8 0.8"
              forcerange="-2 2"/>
  </actuator>

  <sensor>
    <!-- IMU (paper Fig. 1 k); ideal here, the simulator adds noise. No accelerometer sensor:
         the simulator integrates the IMU site's velocity itself (solero.sim.rover), and MuJoCo
         would run mj_rnePostConstraint every step to fill one (4 % of a step). -->
    <gyro name="imu_gyro" site="imu"/>
    <!-- ground truth of the rover centre O -->
    <framepos name="truth_pos" objtype="site" objname="O"/>
    <framequat name="truth_quat" objtype="site" objname="O"/>
    <!-- wheel encoders (ideal here; the simulator adds quantisation) -->
    <jointpos name="enc_front" joint="wheel_front"/>
    <jointpos name="enc_front_left" joint="wheel_front_left"/>
    <jointpos name="enc_front_right" joint="wheel_front_right"/>
    <jointpos name="enc_rear_left" joint="wheel_rear_left"/>
    <jointpos name="enc_rear_right" joint="wheel_rear_right"/>
    <jointpos name="enc_rear" joint="wheel_rear"/>
    <jointvel name="vel_front" joint="wheel_front"/>
    <jointvel name="vel_front_left" joint="wheel_front_left"/>
    <jointvel name="vel_front_right" joint="wheel_front_right"/>
    <jointvel name="vel_rear_left" joint="wheel_rear_left"/>
    <jointvel name="vel_rear_right" joint="wheel_rear_right"/>
    <jointvel name="vel_rear" joint="wheel_rear"/>
    <!-- bogie and fork angle sensors (paper Fig. 1 b), steering angles -->
    <jointpos name="angle_bogie_left" joint="bogie_left"/>
    <jointpos name="angle_bogie_right" joint="bogie_right"/>
    <jointpos name="angle_fork" joint="fork_upper"/>
    <jointpos name="angle_steer_front" joint="steer_front"/>
    <jointpos name="angle_steer_rear" joint="steer_rear"/>
  </sensor>
</mujoco>

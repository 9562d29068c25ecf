<!-- MJCF twin of robots/fivebar/robot.urdf + robot.yaml (same numbers, written by hand for
     the tests): the loop closure is the weld of dummy and tool at the tip P. -->
<mujoco model="fivebar">
  <compiler angle="radian"/>
  <worldbody>
    <body name="ground" pos="0 0 0">
      <geom type="box" size="0.15 0.02 0.01" pos="0 -0.02 0"/>
      <body name="proximal_1" pos="-0.1 0 0" euler="0 0 2.0943951023931953">
        <joint name="mot1" type="hinge" axis="0 0 1"/>
        <inertial pos="0.125 0 0" mass="0.17176657833502193" diaginertia="3.169093370281154e-05 0.0009104630623463116 0.0009104630623463116"/>
        <body name="distal_1" pos="0.25 0 0" euler="0 0 -1.2218212489608584">
          <joint name="elbow_1" type="hinge" axis="0 0 1"/>
          <inertial pos="0.175 0 0" mass="0.1306274225362636" diaginertia="1.5936545549424163e-05 0.0013414565444990695 0.0013414565444990695"/>
          <body name="dummy" pos="0.35 0 0" euler="0 0 -0.8725738534323368">
            <joint name="tip_1" type="hinge" axis="0 0 1"/>
            <inertial pos="0 0 0" mass="1e-09" diaginertia="1e-15 1e-15 1e-15"/>
          </body>
        </body>
      </body>
      <body name="proximal_2" pos="0.1 0 0" euler="0 0 1.047197551196598">
        <joint name="mot2" type="hinge" axis="0 0 1"/>
        <inertial pos="0.125 0 0" mass="0.17176657833502193" diaginertia="3.169093370281154e-05 0.0009104630623463116 0.0009104630623463116"/>
        <body name="distal_2" pos="0.25 0 0" euler="0 0 1.2218212489608582">
          <joint name="elbow_2" type="hinge" axis="0 0 1"/>
          <inertial pos="0.175 0 0" mass="0.1306274225362636" diaginertia="1.5936545549424163e-05 0.0013414565444990695 0.0013414565444990695"/>
          <body name="tool" pos="0.35 0 0" euler="0 0 -2.2690188001574563">
            <inertial pos="0 0 0" mass="0.5" diaginertia="0.00014479166666666669 0.00014479166666666669 0.00015625000000000003"/>
            <geom type="cylinder" size="0.025 0.02"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <equality>
    <weld name="tipweld" body1="dummy" body2="tool"/>
  </equality>
  <actuator>
    <motor joint="mot1"/>
    <position joint="mot2"/>
  </actuator>
</mujoco>

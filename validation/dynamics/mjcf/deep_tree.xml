<mujoco model="deep_tree">
  <compiler angle="radian" inertiafromgeom="false" balanceinertia="false" boundmass="0" boundinertia="0"/>
  <option gravity="0 0 0" timestep="0.001"/>
  <worldbody>
    <body name="bus" pos="0 0 0">
      <freejoint name="bus"/>
      <inertial pos="0 0 0" mass="79.999996" fullinertia="8.9988 10.9988 7.9988 0.3 -0.2 0.15"/>
      <body name="array_py" pos="0.05 0.4 0.1">
        <joint name="array_py" type="hinge" pos="0 0 0" axis="1.0 0.0 0.0"/>
        <inertial pos="0.02 0.55 0.01" mass="4.0" fullinertia="0.35 0.09 0.43 0.01 0.0 0.02"/>
        <body name="array_py_outer" pos="0.0 1.1 0.0">
          <joint name="array_py_outer" type="hinge" pos="0 0 0" axis="0.19518001458970663 0.09759000729485331 0.9759000729485331"/>
          <inertial pos="0.0 0.45 0.03" mass="2.5" fullinertia="0.2 0.05 0.24 0.0 0.01 0.0"/>
          <body name="array_py_tip" pos="0.0 0.9 0.0">
            <joint name="array_py_tip" type="hinge" pos="0 0 0" axis="0.8804509063256238 -0.4402254531628119 0.1760901812651248"/>
            <inertial pos="0.1 0.2 0.0" mass="0.6" fullinertia="0.01 0.02 0.025 0.0 0.0 0.0"/>
          </body>
        </body>
      </body>
      <body name="array_my" pos="0.0 -0.4 0.1">
        <joint name="array_my" type="hinge" pos="0 0 0" axis="1.0 0.0 0.0"/>
        <inertial pos="0.0 -0.55 0.0" mass="4.0" fullinertia="0.35 0.09 0.43 0.0 0.0 0.0"/>
      </body>
      <body name="antenna_boom" pos="0.3 0.0 -0.35">
        <joint name="antenna_boom" type="hinge" pos="0 0 0" axis="0.0 0.9578262852211513 0.2873478855663454"/>
        <inertial pos="0.0 0.0 -0.4" mass="1.5" fullinertia="0.08 0.08 0.01 0.0 0.0 0.0"/>
        <body name="antenna_dish" pos="0.0 0.05 -0.8">
          <joint name="antenna_dish" type="hinge" pos="0 0 0" axis="0.0 0.0 1.0"/>
          <inertial pos="0.05 0.0 -0.1" mass="0.8" fullinertia="0.02 0.03 0.04 0.0 0.0 0.0"/>
        </body>
      </body>
      <body name="rotor_rw1" pos="0 0 0">
        <joint name="rw1" type="hinge" pos="0 0 0" axis="0.5773502691896258 0.5773502691896258 0.5773502691896258"/>
        <inertial pos="0 0 0" mass="1e-06" fullinertia="0.0002999999999999999 0.0002999999999999999 0.0002999999999999999 0.0 0.0 0.0"/>
      </body>
      <body name="rotor_rw2" pos="0 0 0">
        <joint name="rw2" type="hinge" pos="0 0 0" axis="-0.5773502691896258 0.5773502691896258 0.5773502691896258"/>
        <inertial pos="0 0 0" mass="1e-06" fullinertia="0.0002999999999999999 0.0002999999999999999 0.0002999999999999999 0.0 0.0 0.0"/>
      </body>
      <body name="rotor_rw3" pos="0 0 0">
        <joint name="rw3" type="hinge" pos="0 0 0" axis="-0.5773502691896258 -0.5773502691896258 0.5773502691896258"/>
        <inertial pos="0 0 0" mass="1e-06" fullinertia="0.0002999999999999999 0.0002999999999999999 0.0002999999999999999 0.0 0.0 0.0"/>
      </body>
      <body name="rotor_rw4" pos="0 0 0">
        <joint name="rw4" type="hinge" pos="0 0 0" axis="0.5773502691896258 -0.5773502691896258 0.5773502691896258"/>
        <inertial pos="0 0 0" mass="1e-06" fullinertia="0.0002999999999999999 0.0002999999999999999 0.0002999999999999999 0.0 0.0 0.0"/>
      </body>
    </body>
  </worldbody>
</mujoco>

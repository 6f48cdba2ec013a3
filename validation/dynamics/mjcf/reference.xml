<mujoco model="reference">
  <compiler angle="radian" inertiafromgeom="false" balanceinertia="false" boundmass="0" boundinertia="0"/>
  <option gravity="0 0 0" timestep="0.001"/>
  <worldbody>
    <body name="bus" pos="0 0 0">
      <freejoint name="bus"/>
      <inertial pos="0 0 0" mass="59.999996" fullinertia="5.9992 6.9992 4.9992 0.1 -0.05 0.08"/>
      <body name="array_py" pos="0.0 0.3 0.1">
        <joint name="array_py" type="hinge" pos="0 0 0" axis="1.0 0.0 0.0"/>
        <inertial pos="0.0 0.55 0.0" mass="4.0" fullinertia="0.35 0.09 0.43 0.0 0.0 0.0"/>
      </body>
      <body name="array_my" pos="0.0 -0.3 0.1">
        <joint name="array_my" type="hinge" pos="0 0 0" axis="1.0 0.0 0.0"/>
        <inertial pos="0.0 -0.55 0.0" mass="4.0" fullinertia="0.35 0.09 0.43 0.0 0.0 0.0"/>
      </body>
      <body name="rotor_rw1" pos="0 0 0">
        <joint name="rw1" type="hinge" pos="0 0 0" axis="0.5773502691896258 0.5773502691896258 0.5773502691896258"/>
        <inertial pos="0 0 0" mass="1e-06" fullinertia="0.00019999999999999998 0.00019999999999999998 0.00019999999999999998 0.0 0.0 0.0"/>
      </body>
      <body name="rotor_rw2" pos="0 0 0">
        <joint name="rw2" type="hinge" pos="0 0 0" axis="-0.5773502691896258 0.5773502691896258 0.5773502691896258"/>
        <inertial pos="0 0 0" mass="1e-06" fullinertia="0.00019999999999999998 0.00019999999999999998 0.00019999999999999998 0.0 0.0 0.0"/>
      </body>
      <body name="rotor_rw3" pos="0 0 0">
        <joint name="rw3" type="hinge" pos="0 0 0" axis="-0.5773502691896258 -0.5773502691896258 0.5773502691896258"/>
        <inertial pos="0 0 0" mass="1e-06" fullinertia="0.00019999999999999998 0.00019999999999999998 0.00019999999999999998 0.0 0.0 0.0"/>
      </body>
      <body name="rotor_rw4" pos="0 0 0">
        <joint name="rw4" type="hinge" pos="0 0 0" axis="0.5773502691896258 -0.5773502691896258 0.5773502691896258"/>
        <inertial pos="0 0 0" mass="1e-06" fullinertia="0.00019999999999999998 0.00019999999999999998 0.00019999999999999998 0.0 0.0 0.0"/>
      </body>
    </body>
  </worldbody>
</mujoco>

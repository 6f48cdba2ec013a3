<mujoco model="flexible">
  <compiler angle="radian" inertiafromgeom="false" balanceinertia="false" boundmass="0" boundinertia="0"/>
  <option gravity="0 0 0" timestep="0.001"/>
  <worldbody>
    <body name="bus" pos="0 0 0">
      <freejoint name="bus"/>
      <inertial pos="0 0 0" mass="59.999996" fullinertia="6.2992 7.3492 5.2492 0.1 -0.05 0.08"/>
      <body name="array_py" pos="0.003 0.3 0.098">
        <joint name="array_py" type="hinge" pos="0 0 0" axis="1.0 0.0 0.0"/>
        <inertial pos="0.0 0.4514 0.0" mass="2.1" fullinertia="0.2465 0.0338 0.2796 0.0 0.0 0.0"/>
        <body name="array_py_panel" pos="0.0 0.08 0.0">
          <joint name="array_py_panel" type="hinge" pos="0 0 0" axis="1.0 0.0 0.0" stiffness="74.1" damping="0.157" springref="0.026179938779914945"/>
          <inertial pos="0.0 0.5 0.0" mass="2.5" fullinertia="0.2086 0.0521 0.2605 0.0 0.0 0.0"/>
        </body>
      </body>
      <body name="array_my" pos="0.003 -0.3 0.098">
        <joint name="array_my" type="hinge" pos="0 0 0" axis="1.0 0.0 0.0"/>
        <inertial pos="0.0 -0.4514 0.0" mass="2.1" fullinertia="0.2465 0.0338 0.2796 0.0 0.0 0.0"/>
        <body name="array_my_panel" pos="0.0 -0.08 0.0">
          <joint name="array_my_panel" type="hinge" pos="0 0 0" axis="1.0 0.0 0.0" stiffness="74.1" damping="0.157" springref="-0.04363323129985824"/>
          <inertial pos="0.0 -0.5 0.0" mass="2.5" fullinertia="0.2086 0.0521 0.2605 0.0 0.0 0.0"/>
        </body>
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

<!-- hexagonal prism; train object. Written by assets/generate_objects.py. -->
<mujoco model="hexagon">
  <compiler angle="degree"/>
  <asset>
    <material name="hexagon" rgba="0.4 0.6 0.15 1" specular="0.3" shininess="0.3"/>
    <mesh name="hexagon_0" vertex="0.04 0 0 0.02 0.034641 0 -0.02 0.034641 0 -0.04 4.8986e-18 0 -0.02 -0.034641 0 0.02 -0.034641 0 0.04 0 0.04 0.02 0.034641 0.04 -0.02 0.034641 0.04 -0.04 4.8986e-18 0.04 -0.02 -0.034641 0.04 0.02 -0.034641 0.04"/>
  </asset>
  <worldbody>
    <body name="hexagon">
      <geom type="mesh" mesh="hexagon_0" name="hexagon_0" material="hexagon" mass="0.25" condim="3" friction="0.5 0.005 0.0001" pos="0 0 0"/>
    </body>
  </worldbody>
</mujoco>

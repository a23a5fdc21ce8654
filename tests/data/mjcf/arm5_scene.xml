<mujoco model="arm5 scene">
  <!-- The arm, included, and a second worldbody section, as in a menagerie scene.xml. -->
  <include file="arm5.xml"/>
  <statistic center="0.3 0 0.4" extent="1"/>
  <worldbody>
    <light name="side" pos="1 0 1" dir="-1 0 -1"/>
    <body name="table" pos="0.5 0 0">
      <geom type="box" size="0.2 0.2 0.02"/>
    </body>
  </worldbody>
</mujoco>

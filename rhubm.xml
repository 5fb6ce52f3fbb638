<mujoco model="rhubm">
  <compiler angle="radian" autolimits="true"/>
  <option gravity="0 -9.81 0" timestep="0.002"/>
  <worldbody>
    <body name="dh0" pos="0 0 0" quat="0.5 0.5 0.5 0.5">
        <body name="torso_lateral_flexion_link" pos="0 0 0" quat="1 0 0 0">
          <joint name="torso_lateral_flexion" type="hinge" axis="0 0 1" range="-0.7883861670768626 0.68379905698035437" limited="true"/>
          <inertial pos="0 0 0" mass="1e-9" diaginertia="1e-12 1e-12 1e-12"/>
            <body name="torso_flexion_link" pos="0 0 0" quat="0.50000000000000011 0.5 0.5 -0.5">
              <joint name="torso_flexion" type="hinge" axis="0 0 1" range="-0.45748744886200576 1.3304278368809854" limited="true"/>
              <inertial pos="0 0 0" mass="1e-9" diaginertia="1e-12 1e-12 1e-12"/>
                <body name="torso_rotation_link" pos="0 0 0" quat="0.50000000000000011 -0.5 0.5 0.5">
                  <joint name="torso_rotation" type="hinge" axis="0 0 1" range="-1.2801117398752411 1.2801117398752411" limited="true"/>
                  <inertial pos="2.0950277722373596e-17 -2.0950277722373596e-17 0.34214399999999995" mass="47.386000000000003" diaginertia="3.221929297261116 3.221929297261116 0.80548232431527933"/>
                    <body name="shoulder_horizontal_flexion_link" pos="0.2331 0 0.51839999999999986" quat="1 0 0 0">
                      <joint name="shoulder_horizontal_flexion" type="hinge" axis="0 0 1" range="-1.2995721610349777 2.0944125556857154" limited="true"/>
                      <inertial pos="0 0 0" mass="1e-9" diaginertia="1e-12 1e-12 1e-12"/>
                        <body name="shoulder_abduction_link" pos="0 0 0" quat="-0.70710678118654746 0.70710678118654746 0 0">
                          <joint name="shoulder_abduction" type="hinge" axis="0 0 -1" range="0.087266462599716474 2.6179938779914944" limited="true"/>
                          <inertial pos="0 0 0" mass="1e-9" diaginertia="1e-12 1e-12 1e-12"/>
                            <body name="shoulder_rotation_link" pos="0 0.315 1.9288187086570813e-17" quat="0.50000000000000011 -0.5 0.5 0.5">
                              <joint name="shoulder_rotation" type="hinge" axis="0 0 -1" range="-3.0525983150306022 2.2577579203798646" limited="true"/>
                              <inertial pos="-1.087853751682594e-17 -1.087853751682594e-17 -0.17766000000000001" mass="2.7949999999999999" diaginertia="0.028755085495500005 0.028755085495500005 0.0071887713738750039"/>
                                <body name="elbow_flexion_link" pos="0 0 0" quat="4.3297802811774664e-17 -4.3297802811774664e-17 0.70710678118654746 0.70710678118654746">
                                  <joint name="elbow_flexion" type="hinge" axis="0 0 -1" range="0.26179938779914957 2.4434609527920612" limited="true"/>
                                  <inertial pos="0 0 0" mass="1e-9" diaginertia="1e-12 1e-12 1e-12"/>
                                    <body name="forearm_pronation_link" pos="0 0.25 1.5308084989341915e-17" quat="-0.70710678118654746 0.70710678118654746 0 0">
                                      <joint name="forearm_pronation" type="hinge" axis="0 0 -1" range="-1.0471975511965979 3.12413936106985" limited="true"/>
                                      <inertial pos="2.6176825331774675e-17 8.7256084439248923e-18 -0.14250000000000002" mass="1.6082000000000001" diaginertia="0.0092279521125 0.0092279521125 0.0023069880281250022"/>
                                        <body name="wrist_flexion_link" pos="0 0 0" quat="0.50000000000000011 -0.5 0.5 0.5">
                                          <joint name="wrist_flexion" type="hinge" axis="0 0 1" range="-1.2217671283103226 2.7015951491620225" limited="true"/>
                                          <inertial pos="0 0 0" mass="1e-9" diaginertia="1e-12 1e-12 1e-12"/>
                                            <body name="wrist_deviation_link" pos="0 0 0" quat="-0.70710678118654746 0.70710678118654746 0 0">
                                              <joint name="wrist_deviation" type="hinge" axis="0 0 -1" range="-0.17453292519943275 0.43633405832783456" limited="true"/>
                                              <inertial pos="-0.097199999999999995 7.2888325437366259e-34 1.190356688771227e-17" mass="0.55899999999999994" diaginertia="0.00011646548646876 0.00046586194587503978 0.00046586194587503978"/>
                                              <site name="hand" pos="-0.097199999999999995 7.2888325437366259e-34 1.190356688771227e-17" quat="-0.5 -0.5 -0.50000000000000011 0.50000000000000011" size="0.01"/>
                                            </body>
                                        </body>
                                    </body>
                                </body>
                            </body>
                        </body>
                    </body>
                </body>
            </body>
        </body>
    </body>
  </worldbody>
</mujoco>

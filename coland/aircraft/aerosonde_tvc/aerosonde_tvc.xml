<?xml version="1.0"?>
<!--
  aerosonde_tvc: the Aerosonde UAV of Beard & McLain, "Small Unmanned Aircraft" (2012), App. E,
  with mass and inertia scaled by MASS_SCALE so that the paper's initial condition
  (V 46 m/s, alpha 8.2 deg, theta 5.2 deg, gamma -3 deg) is a trim point, and a
  thrust-vectoring engine whose nozzle sits 0.8 m aft of the CG.
  Aerodynamics have exactly the form of the paper's equations (5)-(6); every coefficient is a
  run-time property under aero/coef/. Sources, scaling and sign conventions: ../README.md.
  No <output> section on purpose (cost, and clashes between instances).
-->
<fdm_config name="aerosonde_tvc" version="2.0" release="ALPHA">

  <fileheader>
    <author>coland</author>
    <description>Scaled Aerosonde (Beard and McLain 2012) with a thrust-vectoring nozzle</description>
  </fileheader>

  <metrics>
    <wingarea unit="M2"> 0.55 </wingarea>
    <wingspan unit="M"> 2.8956 </wingspan>
    <chord unit="M"> 0.18994 </chord>
    <htailarea unit="M2"> 0.0 </htailarea>
    <htailarm unit="M"> 0.0 </htailarm>
    <vtailarea unit="M2"> 0.0 </vtailarea>
    <vtailarm unit="M"> 0.0 </vtailarm>
    <location name="AERORP" unit="M"> <x> 0.0 </x> <y> 0.0 </y> <z> 0.0 </z> </location>
    <location name="EYEPOINT" unit="M"> <x> -0.5 </x> <y> 0.0 </y> <z> 0.1 </z> </location>
    <location name="VRP" unit="M"> <x> 0.0 </x> <y> 0.0 </y> <z> 0.0 </z> </location>
  </metrics>

  <!-- MASS_SCALE = 4.28: published 13.5 kg, Jx 0.8244, Jy 1.135, Jz 1.759, Jxz 0.1204 kg m^2,
       all multiplied by MASS_SCALE (see ../README.md, "Scaling"). -->
  <mass_balance negated_crossproduct_inertia="false">
    <ixx unit="KG*M2"> 3.52843 </ixx>
    <iyy unit="KG*M2"> 4.8578 </iyy>
    <izz unit="KG*M2"> 7.52852 </izz>
    <ixy unit="KG*M2"> 0.0 </ixy>
    <ixz unit="KG*M2"> 0.515312 </ixz>
    <iyz unit="KG*M2"> 0.0 </iyz>
    <emptywt unit="KG"> 57.78 </emptywt>
    <location name="CG" unit="M"> <x> 0.0 </x> <y> 0.0 </y> <z> 0.0 </z> </location>
  </mass_balance>

  <!-- Structural frame: x aft, y right, z up; CG at the origin. Three BOGEY contacts are the
       landing gear (main wheels just aft of the CG); the STRUCTURE contacts mark a tail strike
       (aft fuselage/nozzle) and a nose strike (propeller-less nose cone). -->
  <ground_reactions>
    <contact type="BOGEY" name="NOSE">
      <location unit="M"> <x> -0.60 </x> <y> 0.0 </y> <z> -0.32 </z> </location>
      <static_friction> 0.8 </static_friction>
      <dynamic_friction> 0.5 </dynamic_friction>
      <rolling_friction> 0.02 </rolling_friction>
      <spring_coeff unit="N/M"> 6000 </spring_coeff>
      <damping_coeff unit="N/M/SEC"> 600 </damping_coeff>
      <max_steer unit="DEG"> 10 </max_steer>
      <brake_group> NONE </brake_group>
      <retractable> 0 </retractable>
    </contact>
    <contact type="BOGEY" name="LEFT_MAIN">
      <location unit="M"> <x> 0.08 </x> <y> -0.40 </y> <z> -0.32 </z> </location>
      <static_friction> 0.8 </static_friction>
      <dynamic_friction> 0.5 </dynamic_friction>
      <rolling_friction> 0.02 </rolling_friction>
      <spring_coeff unit="N/M"> 12000 </spring_coeff>
      <damping_coeff unit="N/M/SEC"> 900 </damping_coeff>
      <max_steer unit="DEG"> 0 </max_steer>
      <brake_group> LEFT </brake_group>
      <retractable> 0 </retractable>
    </contact>
    <contact type="BOGEY" name="RIGHT_MAIN">
      <location unit="M"> <x> 0.08 </x> <y> 0.40 </y> <z> -0.32 </z> </location>
      <static_friction> 0.8 </static_friction>
      <dynamic_friction> 0.5 </dynamic_friction>
      <rolling_friction> 0.02 </rolling_friction>
      <spring_coeff unit="N/M"> 12000 </spring_coeff>
      <damping_coeff unit="N/M/SEC"> 900 </damping_coeff>
      <max_steer unit="DEG"> 0 </max_steer>
      <brake_group> RIGHT </brake_group>
      <retractable> 0 </retractable>
    </contact>
    <contact type="STRUCTURE" name="TAIL">
      <location unit="M"> <x> 0.95 </x> <y> 0.0 </y> <z> -0.10 </z> </location>
      <static_friction> 0.8 </static_friction>
      <dynamic_friction> 0.5 </dynamic_friction>
      <spring_coeff unit="N/M"> 20000 </spring_coeff>
      <damping_coeff unit="N/M/SEC"> 2000 </damping_coeff>
    </contact>
    <contact type="STRUCTURE" name="NOSE_CONE">
      <location unit="M"> <x> -0.80 </x> <y> 0.0 </y> <z> -0.05 </z> </location>
      <static_friction> 0.8 </static_friction>
      <dynamic_friction> 0.5 </dynamic_friction>
      <spring_coeff unit="N/M"> 20000 </spring_coeff>
      <damping_coeff unit="N/M/SEC"> 2000 </damping_coeff>
    </contact>
  </ground_reactions>

  <!-- Electric engine + direct thruster: thrust [lbf] = throttle * (P / 745.7) * 550, no spool
       dynamics. P = 48.768 W gives 160 N at full throttle (a steady +5 deg climb at 46 m/s needs 88.8 N).
       <orient> (not <pointing>) makes propulsion/engine[0]/pitch-angle-rad writable: the thrust
       direction in body axes is (cos p, 0, -sin p), so with the nozzle aft of the CG a positive
       angle gives a nose-down moment M = -l T sin p. -->
  <propulsion>
    <engine name="motor">
      <electric_engine name="motor">
        <power unit="WATTS"> 48.768 </power>
      </electric_engine>
      <thruster name="nozzle">
        <direct name="nozzle"/>
        <location unit="M"> <x> 0.8 </x> <y> 0.0 </y> <z> 0.0 </z> </location>
        <orient unit="DEG"> <roll> 0 </roll> <pitch> 0 </pitch> <yaw> 0 </yaw> </orient>
      </thruster>
    </engine>
  </propulsion>

  <!-- Command inputs are normalised (-1..1 = -20..+20 deg); trim writes fcs/pitch-trim-cmd-norm.
       Each surface: summer -> scale to radians -> servo (first-order lag, rate limit, clip). -->
  <flight_control name="aerosonde_tvc FCS">
    <property value="0.0">fcs/tvc-cmd-norm</property>
    <property value="0.0">fcs/tvc-trim-cmd-norm</property>
    <property value="0.0">fcs/elevator-trim-rad</property>
    <property value="0.0">fcs/tvc-trim-rad</property>

    <channel name="Pitch">
      <summer name="fcs/pitch-trim-sum">
        <input>fcs/elevator-cmd-norm</input>
        <input>fcs/pitch-trim-cmd-norm</input>
        <clipto> <min> -1 </min> <max> 1 </max> </clipto>
      </summer>
      <aerosurface_scale name="fcs/elevator-cmd-rad">
        <input>fcs/pitch-trim-sum</input>
        <range> <min> -0.3490658503988659 </min> <max> 0.3490658503988659 </max> </range>
      </aerosurface_scale>
      <actuator name="fcs/elevator-servo">
        <input>fcs/elevator-cmd-rad</input>
        <lag> 30 </lag>
        <rate_limit> 2.0943951 </rate_limit>
        <clipto> <min> -0.3490658503988659 </min> <max> 0.3490658503988659 </max> </clipto>
        <output>fcs/elevator-pos-rad</output>
      </actuator>
    </channel>

    <channel name="Roll">
      <aerosurface_scale name="fcs/aileron-cmd-rad">
        <input>fcs/aileron-cmd-norm</input>
        <range> <min> -0.3490658503988659 </min> <max> 0.3490658503988659 </max> </range>
      </aerosurface_scale>
      <actuator name="fcs/aileron-servo">
        <input>fcs/aileron-cmd-rad</input>
        <lag> 30 </lag>
        <rate_limit> 2.0943951 </rate_limit>
        <clipto> <min> -0.3490658503988659 </min> <max> 0.3490658503988659 </max> </clipto>
        <output>fcs/left-aileron-pos-rad</output>
      </actuator>
      <pure_gain name="fcs/right-aileron-mirror">
        <input>fcs/aileron-servo</input>
        <gain> -1 </gain>
        <output>fcs/right-aileron-pos-rad</output>
      </pure_gain>
    </channel>

    <channel name="Yaw">
      <aerosurface_scale name="fcs/rudder-cmd-rad">
        <input>fcs/rudder-cmd-norm</input>
        <range> <min> -0.3490658503988659 </min> <max> 0.3490658503988659 </max> </range>
      </aerosurface_scale>
      <actuator name="fcs/rudder-servo">
        <input>fcs/rudder-cmd-rad</input>
        <lag> 30 </lag>
        <rate_limit> 2.0943951 </rate_limit>
        <clipto> <min> -0.3490658503988659 </min> <max> 0.3490658503988659 </max> </clipto>
        <output>fcs/rudder-pos-rad</output>
      </actuator>
    </channel>

    <channel name="TVC">
      <summer name="fcs/tvc-trim-sum">
        <input>fcs/tvc-cmd-norm</input>
        <input>fcs/tvc-trim-cmd-norm</input>
        <clipto> <min> -1 </min> <max> 1 </max> </clipto>
      </summer>
      <aerosurface_scale name="fcs/tvc-cmd-rad">
        <input>fcs/tvc-trim-sum</input>
        <range> <min> -0.3490658503988659 </min> <max> 0.3490658503988659 </max> </range>
      </aerosurface_scale>
      <actuator name="fcs/tvc-servo">
        <input>fcs/tvc-cmd-rad</input>
        <lag> 30 </lag>
        <rate_limit> 2.0943951 </rate_limit>
        <clipto> <min> -0.3490658503988659 </min> <max> 0.3490658503988659 </max> </clipto>
        <output>fcs/tvc-pos-rad</output>
        <output>propulsion/engine[0]/pitch-angle-rad</output>
      </actuator>
    </channel>
    <!-- Speed brake (issue 13): a drag device for the approach. Command 0..1 (0 = stowed;
         fcs/speedbrake-cmd-norm and -pos-norm are JSBSim FCS built-ins, so not declared here),
         one servo: rate limit 0.6667 /s (full travel in 1.5 s), no lag, clipped to 0..1. Its
         drag is the DRAG axis's second function below (aero/coef/CDsb per unit deployment);
         stowed, it adds exactly 0 and the aircraft flies as before. -->
    <channel name="SpeedBrake">
      <actuator name="fcs/speedbrake-servo">
        <input>fcs/speedbrake-cmd-norm</input>
        <rate_limit> 0.6666666666666666 </rate_limit>
        <clipto> <min> 0 </min> <max> 1 </max> </clipto>
        <output>fcs/speedbrake-pos-norm</output>
      </actuator>
    </channel>
    <!-- Harness support, computed at the full FDM rate in C++ so Python need not read every tick:
         control effort J1 = integral (de - de_trim)^2 dt and J2 = integral (dT - dT_trim)^2 dt
         [rad^2 s] (trapezoidal, JSBSim integrator), and one "any contact" flag (sum of the
         WOW flags of every gear and structure contact). The harness writes the *-trim-rad
         properties at reset. -->
    <channel name="Effort">
      <fcs_function name="fcs/elevator-dev-sq">
        <function>
          <pow> <difference> <property>fcs/elevator-pos-rad</property> <property>fcs/elevator-trim-rad</property> </difference> <value>2</value> </pow>
        </function>
      </fcs_function>
      <integrator name="fcs/J1-rad2s">
        <input>fcs/elevator-dev-sq</input>
        <c1> 1.0 </c1>
      </integrator>
      <fcs_function name="fcs/tvc-dev-sq">
        <function>
          <pow> <difference> <property>fcs/tvc-pos-rad</property> <property>fcs/tvc-trim-rad</property> </difference> <value>2</value> </pow>
        </function>
      </fcs_function>
      <integrator name="fcs/J2-rad2s">
        <input>fcs/tvc-dev-sq</input>
        <c1> 1.0 </c1>
      </integrator>
      <summer name="fcs/contact-any">
        <input>gear/unit[0]/WOW</input>
        <input>gear/unit[1]/WOW</input>
        <input>gear/unit[2]/WOW</input>
        <input>contact/unit[3]/WOW</input>
        <input>contact/unit[4]/WOW</input>
      </summer>
    </channel>
  </flight_control>

  <!-- Aerodynamics: the paper's eqs. (5)-(6). Forces in wind axes (DRAG, SIDE, LIFT), moments in
       body axes. Rates are non-dimensional: q c/(2V) (aero/ci2vel), p b/(2V), r b/(2V)
       (aero/bi2vel), with air-relative body rates. Coefficients absent from the source set are 0. -->
  <aerodynamics>
    <!-- drag: Beard & McLain CD = CDp + (CL0 + CLa a)^2 / (pi e AR), expanded -->
    <property value="0.04551890">aero/coef/CD0</property>
    <property value="0.04482294">aero/coef/CDalpha</property>
    <property value="0.27614130">aero/coef/CDalpha2</property>
    <property value="0.0">aero/coef/CDq</property>
    <!-- speed brake: drag coefficient increment at full deployment (coland/aircraft/README.md) -->
    <property value="0.10">aero/coef/CDsb</property>
    <!-- lift -->
    <property value="0.28">aero/coef/CL0</property>
    <property value="3.45">aero/coef/CLalpha</property>
    <property value="0.0">aero/coef/CLq</property>
    <property value="-0.36">aero/coef/CLde</property>
    <!-- side force -->
    <property value="0.0">aero/coef/CY0</property>
    <property value="-0.98">aero/coef/CYbeta</property>
    <property value="0.0">aero/coef/CYp</property>
    <property value="0.0">aero/coef/CYr</property>
    <property value="0.0">aero/coef/CYda_alpha</property>
    <property value="0.0">aero/coef/CYda</property>
    <property value="0.0">aero/coef/CYdr_alpha</property>
    <property value="-0.17">aero/coef/CYdr</property>
    <!-- pitch -->
    <property value="-0.02338">aero/coef/Cm0</property>
    <property value="-0.38">aero/coef/Cmalpha</property>
    <property value="-3.6">aero/coef/Cmq</property>
    <property value="-0.5">aero/coef/Cmde</property>
    <!-- roll -->
    <property value="0.0">aero/coef/Clalpha</property>
    <property value="-0.12">aero/coef/Clbeta</property>
    <property value="-0.26">aero/coef/Clp</property>
    <property value="0.14">aero/coef/Clr</property>
    <property value="0.0">aero/coef/Clda_alpha</property>
    <property value="0.08">aero/coef/Clda</property>
    <property value="0.0">aero/coef/Cldr_alpha</property>
    <property value="0.105">aero/coef/Cldr</property>
    <!-- yaw -->
    <property value="0.0">aero/coef/Cnalpha</property>
    <property value="0.25">aero/coef/Cnbeta</property>
    <property value="0.022">aero/coef/Cnp</property>
    <property value="-0.35">aero/coef/Cnr</property>
    <property value="0.0">aero/coef/Cnda_alpha</property>
    <property value="0.06">aero/coef/Cnda</property>
    <property value="0.0">aero/coef/Cndr_alpha</property>
    <property value="-0.032">aero/coef/Cndr</property>

    <axis name="DRAG">
      <function name="aero/force/drag_lbs">
        <description>qS (CD0 + CDa a + CDa2 a^2 + CDq q c/2V)</description>
        <product>
          <property>aero/qbar-area</property>
          <sum>
            <property>aero/coef/CD0</property>
            <product> <property>aero/coef/CDalpha</property> <property>aero/alpha-rad</property> </product>
            <product> <property>aero/coef/CDalpha2</property> <property>aero/alpha-rad</property> <property>aero/alpha-rad</property> </product>
            <product> <property>aero/coef/CDq</property> <property>aero/ci2vel</property> <property>velocities/q-aero-rad_sec</property> </product>
          </sum>
        </product>
      </function>
      <function name="aero/force/speedbrake_drag_lbs">
        <description>qS CDsb (speed brake deployment 0..1)</description>
        <product>
          <property>aero/qbar-area</property>
          <property>aero/coef/CDsb</property>
          <property>fcs/speedbrake-pos-norm</property>
        </product>
      </function>
    </axis>

    <axis name="SIDE">
      <function name="aero/force/side_lbs">
        <description>qS (CY0 + CYb b + (CYp p + CYr r) b/2V + (CYda_a a + CYda) da + (CYdr_a a + CYdr) dr)</description>
        <product>
          <property>aero/qbar-area</property>
          <sum>
            <property>aero/coef/CY0</property>
            <product> <property>aero/coef/CYbeta</property> <property>aero/beta-rad</property> </product>
            <product> <property>aero/coef/CYp</property> <property>aero/bi2vel</property> <property>velocities/p-aero-rad_sec</property> </product>
            <product> <property>aero/coef/CYr</property> <property>aero/bi2vel</property> <property>velocities/r-aero-rad_sec</property> </product>
            <product>
              <sum> <product> <property>aero/coef/CYda_alpha</property> <property>aero/alpha-rad</property> </product> <property>aero/coef/CYda</property> </sum>
              <property>fcs/left-aileron-pos-rad</property>
            </product>
            <product>
              <sum> <product> <property>aero/coef/CYdr_alpha</property> <property>aero/alpha-rad</property> </product> <property>aero/coef/CYdr</property> </sum>
              <property>fcs/rudder-pos-rad</property>
            </product>
          </sum>
        </product>
      </function>
    </axis>

    <axis name="LIFT">
      <function name="aero/force/lift_lbs">
        <description>qS (CL0 + CLa a + CLq q c/2V + CLde de)</description>
        <product>
          <property>aero/qbar-area</property>
          <sum>
            <property>aero/coef/CL0</property>
            <product> <property>aero/coef/CLalpha</property> <property>aero/alpha-rad</property> </product>
            <product> <property>aero/coef/CLq</property> <property>aero/ci2vel</property> <property>velocities/q-aero-rad_sec</property> </product>
            <product> <property>aero/coef/CLde</property> <property>fcs/elevator-pos-rad</property> </product>
          </sum>
        </product>
      </function>
    </axis>

    <axis name="ROLL">
      <function name="aero/moment/roll_lbsft">
        <description>qSb (Cla a + Clb b + (Clp p + Clr r) b/2V + (Clda_a a + Clda) da + (Cldr_a a + Cldr) dr)</description>
        <product>
          <property>aero/qbar-area</property>
          <property>metrics/bw-ft</property>
          <sum>
            <product> <property>aero/coef/Clalpha</property> <property>aero/alpha-rad</property> </product>
            <product> <property>aero/coef/Clbeta</property> <property>aero/beta-rad</property> </product>
            <product> <property>aero/coef/Clp</property> <property>aero/bi2vel</property> <property>velocities/p-aero-rad_sec</property> </product>
            <product> <property>aero/coef/Clr</property> <property>aero/bi2vel</property> <property>velocities/r-aero-rad_sec</property> </product>
            <product>
              <sum> <product> <property>aero/coef/Clda_alpha</property> <property>aero/alpha-rad</property> </product> <property>aero/coef/Clda</property> </sum>
              <property>fcs/left-aileron-pos-rad</property>
            </product>
            <product>
              <sum> <product> <property>aero/coef/Cldr_alpha</property> <property>aero/alpha-rad</property> </product> <property>aero/coef/Cldr</property> </sum>
              <property>fcs/rudder-pos-rad</property>
            </product>
          </sum>
        </product>
      </function>
    </axis>

    <axis name="PITCH">
      <function name="aero/moment/pitch_lbsft">
        <description>qSc (Cm0 + Cma a + Cmq q c/2V + Cmde de)</description>
        <product>
          <property>aero/qbar-area</property>
          <property>metrics/cbarw-ft</property>
          <sum>
            <property>aero/coef/Cm0</property>
            <product> <property>aero/coef/Cmalpha</property> <property>aero/alpha-rad</property> </product>
            <product> <property>aero/coef/Cmq</property> <property>aero/ci2vel</property> <property>velocities/q-aero-rad_sec</property> </product>
            <product> <property>aero/coef/Cmde</property> <property>fcs/elevator-pos-rad</property> </product>
          </sum>
        </product>
      </function>
    </axis>

    <axis name="YAW">
      <function name="aero/moment/yaw_lbsft">
        <description>qSb (Cna a + Cnb b + (Cnp p + Cnr r) b/2V + (Cnda_a a + Cnda) da + (Cndr_a a + Cndr) dr)</description>
        <product>
          <property>aero/qbar-area</property>
          <property>metrics/bw-ft</property>
          <sum>
            <product> <property>aero/coef/Cnalpha</property> <property>aero/alpha-rad</property> </product>
            <product> <property>aero/coef/Cnbeta</property> <property>aero/beta-rad</property> </product>
            <product> <property>aero/coef/Cnp</property> <property>aero/bi2vel</property> <property>velocities/p-aero-rad_sec</property> </product>
            <product> <property>aero/coef/Cnr</property> <property>aero/bi2vel</property> <property>velocities/r-aero-rad_sec</property> </product>
            <product>
              <sum> <product> <property>aero/coef/Cnda_alpha</property> <property>aero/alpha-rad</property> </product> <property>aero/coef/Cnda</property> </sum>
              <property>fcs/left-aileron-pos-rad</property>
            </product>
            <product>
              <sum> <product> <property>aero/coef/Cndr_alpha</property> <property>aero/alpha-rad</property> </product> <property>aero/coef/Cndr</property> </sum>
              <property>fcs/rudder-pos-rad</property>
            </product>
          </sum>
        </product>
      </function>
    </axis>
  </aerodynamics>

</fdm_config>

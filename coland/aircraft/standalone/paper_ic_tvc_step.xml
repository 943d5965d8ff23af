<?xml version="1.0"?>
<runscript name="aerosonde_tvc: paper IC, trim commands, TVC step">
  <description>
    Standalone check of aircraft/aerosonde_tvc with JSBSim's own program (no coland code):
    start at the paper's IC (paper_ic.xml), hold the trim commands of the trim table at 510 m,
    step the TVC nozzle to +5 deg at t = 5 s, back to 0 at t = 10 s, fly to t = 20 s.
  </description>
  <use aircraft="aerosonde_tvc" initialize="../standalone/paper_ic"/>
  <run start="0.0" end="20.0" dt="0.008333333333333333">
    <event name="trim commands">
      <description>Trim at 510 m, 46 m/s, gamma -3 deg: elevator -8.908 deg, throttle 0.0600.</description>
      <condition> simulation/sim-time-sec ge 0.0 </condition>
      <set name="propulsion/engine[0]/set-running" value="1"/>
      <set name="fcs/pitch-trim-cmd-norm" value="-0.445404"/>
      <set name="fcs/throttle-cmd-norm[0]" value="0.060007"/>
      <notify>
        <property caption="h_agl_ft">position/h-agl-ft</property>
        <property caption="gamma_deg">flight-path/gamma-deg</property>
        <property caption="alpha_deg">aero/alpha-deg</property>
      </notify>
    </event>
    <event name="TVC step +5 deg">
      <condition> simulation/sim-time-sec ge 5.0 </condition>
      <set name="fcs/tvc-cmd-norm" value="0.25"/>
      <notify>
        <property caption="theta_deg">attitude/theta-deg</property>
        <property caption="alpha_deg">aero/alpha-deg</property>
      </notify>
    </event>
    <event name="TVC back to 0">
      <condition> simulation/sim-time-sec ge 10.0 </condition>
      <set name="fcs/tvc-cmd-norm" value="0.0"/>
      <notify>
        <property caption="tvc_pos_rad">fcs/tvc-pos-rad</property>
        <property caption="theta_deg">attitude/theta-deg</property>
        <property caption="alpha_deg">aero/alpha-deg</property>
        <property caption="q_rad_sec">velocities/q-rad_sec</property>
      </notify>
    </event>
    <event name="end of run">
      <condition> simulation/sim-time-sec ge 19.99 </condition>
      <notify>
        <property caption="h_agl_ft">position/h-agl-ft</property>
        <property caption="vt_fps">velocities/vt-fps</property>
        <property caption="gamma_deg">flight-path/gamma-deg</property>
        <property caption="alpha_deg">aero/alpha-deg</property>
        <property caption="theta_deg">attitude/theta-deg</property>
        <property caption="wow">gear/wow</property>
      </notify>
    </event>
  </run>
</runscript>

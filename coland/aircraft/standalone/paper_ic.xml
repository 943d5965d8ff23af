<?xml version="1.0"?>
<!--
  The paper's initial condition at the middle agent's height (Table 4): 510 m above flat ground
  at sea level, V 46 m/s, alpha 8.2 deg, theta 5.2 deg (so gamma -3 deg), wings level, heading
  north. Used by paper_ic_tvc_step.xml; see ../README.md, "Standalone check".
-->
<initialize name="paper_ic">
  <latitude unit="DEG"> 0.0 </latitude>
  <longitude unit="DEG"> 0.0 </longitude>
  <elevation unit="M"> 0.0 </elevation>
  <altitude unit="M"> 510.0 </altitude> <!-- above ground level -->
  <vt unit="M/S"> 46.0 </vt>
  <alpha unit="DEG"> 8.2 </alpha>
  <beta unit="DEG"> 0.0 </beta>
  <phi unit="DEG"> 0.0 </phi>
  <theta unit="DEG"> 5.2 </theta>
  <!-- A version-1 IC file applies theta first, then gamma and alpha, and alpha keeps gamma:
       without gamma the file would give theta 13.4 deg and gamma +5.2 deg. -->
  <gamma unit="DEG"> -3.0 </gamma>
  <psi unit="DEG"> 0.0 </psi>
  <running> 0 </running>
</initialize>

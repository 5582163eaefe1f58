<edges>
    <edge id="main_up" from="n_main_start" to="n_mp" numLanes="1" speed="33.333333" length="2000.000" priority="3"/>
    <edge id="ramp" from="n_ramp_start" to="n_mp" numLanes="1" speed="16.666667" length="700.000" priority="2"/>
    <edge id="acc" from="n_mp" to="n_acc_end" numLanes="2" speed="33.333333" length="240.000" priority="3"/>
    <edge id="main_down" from="n_acc_end" to="n_main_end" numLanes="1" speed="33.333333" length="500.000" priority="3"/>
</edges>

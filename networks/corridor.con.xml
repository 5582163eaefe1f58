<connections>
    <connection from="main_up" to="acc" fromLane="0" toLane="1"/>
    <connection from="ramp" to="acc" fromLane="0" toLane="0"/>
    <connection from="acc" to="main_down" fromLane="1" toLane="0"/>
</connections>

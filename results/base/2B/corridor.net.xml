<?xml version="1.0" encoding="UTF-8"?>

<!-- generated on 2026-12-14T05:08:46.706447+00:00 by Eclipse SUMO netconvert 1.28.0
<netconvertConfiguration xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/netconvertConfiguration.xsd">

    <input>
        <node-files value="corridor.nod.xml"/>
        <edge-files value="corridor.edg.xml"/>
        <connection-files value="corridor.con.xml"/>
    </input>

    <output>
        <precision value="4"/>
        <output-file value="corridor.net.xml"/>
    </output>

    <processing>
        <offset.disable-normalization value="true"/>
    </processing>

    <junctions>
        <no-internal-links value="true"/>
        <no-turnarounds value="true"/>
        <junctions.corner-detail value="0"/>
    </junctions>

    <report>
        <no-warnings value="true"/>
    </report>

</netconvertConfiguration>
-->

<net version="1.20" limitTurnSpeed="5.5000" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/net_file.xsd">

    <location netOffset="0.0000,0.0000" convBoundary="-2000.0000,-60.0000,740.0000,0.0000" origBoundary="-2000.0000,-60.0000,740.0000,0.0000" projParameter="!"/>

    <edge id="acc" from="n_mp" to="n_acc_end" priority="3" length="240.0000">
        <lane id="acc_0" index="0" speed="33.3333" length="240.0000" acceleration="1" shape="0.0000,-4.8000 240.0000,-4.8000"/>
        <lane id="acc_1" index="1" speed="33.3333" length="240.0000" shape="0.0000,-1.6000 240.0000,-1.6000"/>
    </edge>
    <edge id="main_down" from="n_acc_end" to="n_main_end" priority="3" length="500.0000">
        <lane id="main_down_0" index="0" speed="33.3333" length="500.0000" shape="240.0000,-1.6000 740.0000,-1.6000"/>
    </edge>
    <edge id="main_up" from="n_main_start" to="n_mp" priority="3" length="2000.0000">
        <lane id="main_up_0" index="0" speed="33.3333" length="2000.0000" shape="-2000.0000,-1.6000 -37.1959,-1.6000"/>
    </edge>
    <edge id="ramp" from="n_ramp_start" to="n_mp" priority="2" length="700.0000">
        <lane id="ramp_0" index="0" speed="16.6667" length="700.0000" shape="-697.2869,-61.5941 -37.1957,-4.8059"/>
    </edge>

    <junction id="n_acc_end" type="priority" x="240.0000" y="0.0000" incLanes="acc_0 acc_1" intLanes="" shape="240.0000,0.0000 240.0000,-6.4000 240.0000,0.0000" radius="0.0000">
        <request index="0" response="0" foes="0"/>
    </junction>
    <junction id="n_main_end" type="dead_end" x="740.0000" y="0.0000" incLanes="main_down_0" intLanes="" shape="740.0000,-3.2000 740.0000,0.0000" radius="0.0000"/>
    <junction id="n_main_start" type="dead_end" x="-2000.0000" y="0.0000" incLanes="" intLanes="" shape="-2000.0000,0.0000 -2000.0000,-3.2000" radius="0.0000"/>
    <junction id="n_mp" type="priority" x="0.0000" y="0.0000" incLanes="ramp_0 main_up_0" intLanes="" shape="0.0000,0.0000 0.0000,-6.4000 -37.0586,-6.4000 -37.3328,-3.2118 -37.1959,-3.2000 -37.1959,0.0000" radius="0.0000">
        <request index="0" response="00" foes="00"/>
        <request index="1" response="00" foes="00"/>
    </junction>
    <junction id="n_ramp_start" type="dead_end" x="-697.4240" y="-60.0000" incLanes="" intLanes="" shape="-697.4240,-60.0000 -697.1497,-63.1882" radius="0.0000"/>

    <connection from="acc" to="main_down" fromLane="1" toLane="0" dir="s" state="M"/>
    <connection from="main_up" to="acc" fromLane="0" toLane="1" dir="s" state="M"/>
    <connection from="ramp" to="acc" fromLane="0" toLane="0" dir="s" state="M"/>

</net>

<?xml version="1.0" encoding="UTF-8"?>

<!-- generated on 2026-12-14T05:15:32.684154+00:00 by Eclipse SUMO libsumo 1.28.0
<libsumoConfiguration xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/libsumoConfiguration.xsd">

    <input>
        <net-file value="results/base/2A/corridor.net.xml"/>
        <route-files value="results/base/2A/routes.rou.xml"/>
        <additional-files value="results/base/2A/detectors.add.xml"/>
    </input>

    <output>
        <fcd-output value="results/base/2A/sumo_fcd.parquet"/>
        <fcd-output.attributes value="id,lane,pos,speed"/>
        <tripinfo-output value="results/base/2A/sumo_tripinfo.parquet"/>
        <tripinfo-output.write-unfinished value="true"/>
        <collision-output value="results/base/2A/sumo_collisions.xml"/>
        <statistic-output value="results/base/2A/sumo_statistics.xml"/>
    </output>

    <time>
        <begin value="0"/>
        <end value="7200"/>
        <step-length value="0.1"/>
    </time>

    <processing>
        <collision.action value="warn"/>
        <collision.check-junctions value="true"/>
        <collision.mingap-factor value="0"/>
        <time-to-teleport value="300"/>
    </processing>

    <report>
        <log value="results/base/2A/sumo.log"/>
        <duration-log.disable value="true"/>
        <no-step-log value="true"/>
    </report>

    <fcd_device>
        <device.fcd.period value="1"/>
    </fcd_device>

    <random_number>
        <seed value="1"/>
    </random_number>

</libsumoConfiguration>
-->

<collisions xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/collision_file.xsd">
</collisions>

<?xml version="1.0" encoding="UTF-8"?>

<!-- generated on 2026-12-14T05:14:46.594355+00:00 by Eclipse SUMO libsumo 1.28.0
<libsumoConfiguration xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/libsumoConfiguration.xsd">

    <input>
        <net-file value="results/base/1A/corridor.net.xml"/>
        <route-files value="results/base/1A/routes.rou.xml"/>
        <additional-files value="results/base/1A/detectors.add.xml"/>
    </input>

    <output>
        <fcd-output value="results/base/1A/sumo_fcd.parquet"/>
        <fcd-output.attributes value="id,lane,pos,speed"/>
        <tripinfo-output value="results/base/1A/sumo_tripinfo.parquet"/>
        <tripinfo-output.write-unfinished value="true"/>
        <collision-output value="results/base/1A/sumo_collisions.xml"/>
        <statistic-output value="results/base/1A/sumo_statistics.xml"/>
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
        <log value="results/base/1A/sumo.log"/>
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

<statistics xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/statistic_file.xsd">
    <performance clockBegin="1797225286.60" clockEnd="1797225298.19" clockDuration="11.59" traciDuration="0.00" realTimeFactor="621.06" vehicleUpdatesPerSecond="0.00" personUpdatesPerSecond="0.00" begin="0.00" end="7200.00" duration="7200.00"/>
    <vehicles loaded="3750" inserted="3750" running="41" waiting="0"/>
    <teleports total="0" jam="0" yield="0" wrongLane="0"/>
    <safety collisions="0" emergencyStops="0" emergencyBraking="1"/>
    <persons loaded="0" running="0" jammed="0"/>
    <personTeleports total="0" abortWait="0" wrongDest="0"/>
    <vehicleTripStatistics count="3750" routeLength="2518.16" speed="28.71" duration="87.68" waitingTime="0.41" timeLoss="8.87" departDelay="0.60" departDelayWaiting="0.00" totalTravelTime="328801.00" totalDepartDelay="2246.25"/>
    <pedestrianStatistics number="0" routeLength="0.00" duration="0.00" timeLoss="0.00"/>
    <rideStatistics number="0"/>
    <transportStatistics number="0"/>
</statistics>

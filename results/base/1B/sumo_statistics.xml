<?xml version="1.0" encoding="UTF-8"?>

<!-- generated on 2026-12-14T05:15:00.870435+00:00 by Eclipse SUMO libsumo 1.28.0
<libsumoConfiguration xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/libsumoConfiguration.xsd">

    <input>
        <net-file value="results/base/1B/corridor.net.xml"/>
        <route-files value="results/base/1B/routes.rou.xml"/>
        <additional-files value="results/base/1B/detectors.add.xml"/>
    </input>

    <output>
        <fcd-output value="results/base/1B/sumo_fcd.parquet"/>
        <fcd-output.attributes value="id,lane,pos,speed"/>
        <tripinfo-output value="results/base/1B/sumo_tripinfo.parquet"/>
        <tripinfo-output.write-unfinished value="true"/>
        <collision-output value="results/base/1B/sumo_collisions.xml"/>
        <statistic-output value="results/base/1B/sumo_statistics.xml"/>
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
        <log value="results/base/1B/sumo.log"/>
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
    <performance clockBegin="1797225300.87" clockEnd="1797225313.46" clockDuration="12.59" traciDuration="0.00" realTimeFactor="572.11" vehicleUpdatesPerSecond="0.00" personUpdatesPerSecond="0.00" begin="0.00" end="7200.00" duration="7200.00"/>
    <vehicles loaded="3931" inserted="3931" running="43" waiting="0"/>
    <teleports total="0" jam="0" yield="0" wrongLane="0"/>
    <safety collisions="0" emergencyStops="0" emergencyBraking="1"/>
    <persons loaded="0" running="0" jammed="0"/>
    <personTeleports total="0" abortWait="0" wrongDest="0"/>
    <vehicleTripStatistics count="3931" routeLength="2468.41" speed="27.54" duration="89.51" waitingTime="0.55" timeLoss="11.37" departDelay="0.58" departDelayWaiting="0.00" totalTravelTime="351855.20" totalDepartDelay="2286.00"/>
    <pedestrianStatistics number="0" routeLength="0.00" duration="0.00" timeLoss="0.00"/>
    <rideStatistics number="0"/>
    <transportStatistics number="0"/>
</statistics>

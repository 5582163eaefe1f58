<additional>
    <instantInductionLoop id="entry_main" lane="main_up_0" pos="100.000" file="sumo_passages.parquet"/>
    <instantInductionLoop id="entry_ramp" lane="ramp_0" pos="100.000" file="sumo_passages.parquet"/>
    <instantInductionLoop id="exit" lane="main_down_0" pos="400.000" file="sumo_passages.parquet"/>
    <inductionLoop id="xs_500" lane="main_up_0" pos="500.000" period="300" file="sumo_cross_sections.parquet"/>
    <inductionLoop id="xs_600" lane="main_up_0" pos="600.000" period="300" file="sumo_cross_sections.parquet"/>
    <inductionLoop id="xs_700" lane="main_up_0" pos="700.000" period="300" file="sumo_cross_sections.parquet"/>
    <inductionLoop id="xs_800" lane="main_up_0" pos="800.000" period="300" file="sumo_cross_sections.parquet"/>
    <inductionLoop id="xs_900" lane="main_up_0" pos="900.000" period="300" file="sumo_cross_sections.parquet"/>
    <inductionLoop id="xs_1000" lane="main_up_0" pos="1000.000" period="300" file="sumo_cross_sections.parquet"/>
    <inductionLoop id="xs_1100" lane="main_up_0" pos="1100.000" period="300" file="sumo_cross_sections.parquet"/>
    <inductionLoop id="xs_1200" lane="main_up_0" pos="1200.000" period="300" file="sumo_cross_sections.parquet"/>
    <inductionLoop id="xs_1300" lane="main_up_0" pos="1300.000" period="300" file="sumo_cross_sections.parquet"/>
    <inductionLoop id="xs_1400" lane="main_up_0" pos="1400.000" period="300" file="sumo_cross_sections.parquet"/>
    <inductionLoop id="xs_1500" lane="main_up_0" pos="1500.000" period="300" file="sumo_cross_sections.parquet"/>
    <inductionLoop id="xs_1600" lane="main_up_0" pos="1600.000" period="300" file="sumo_cross_sections.parquet"/>
    <inductionLoop id="xs_1700" lane="main_up_0" pos="1700.000" period="300" file="sumo_cross_sections.parquet"/>
    <inductionLoop id="xs_1800" lane="main_up_0" pos="1800.000" period="300" file="sumo_cross_sections.parquet"/>
    <inductionLoop id="xs_1900" lane="main_up_0" pos="1900.000" period="300" file="sumo_cross_sections.parquet"/>
    <inductionLoop id="xs_2000" lane="acc_1" pos="0.000" period="300" file="sumo_cross_sections.parquet"/>
    <inductionLoop id="xs_2100" lane="acc_1" pos="100.000" period="300" file="sumo_cross_sections.parquet"/>
    <inductionLoop id="xs_2200" lane="acc_1" pos="200.000" period="300" file="sumo_cross_sections.parquet"/>
    <inductionLoop id="xs_2300" lane="main_down_0" pos="60.000" period="300" file="sumo_cross_sections.parquet"/>
    <inductionLoop id="xs_2400" lane="main_down_0" pos="160.000" period="300" file="sumo_cross_sections.parquet"/>
    <inductionLoop id="xs_2500" lane="main_down_0" pos="260.000" period="300" file="sumo_cross_sections.parquet"/>
</additional>

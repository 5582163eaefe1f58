<nodes>
    <node id="n_main_start" x="-2000.000" y="0.000" type="dead_end" radius="0"/>
    <node id="n_ramp_start" x="-697.424" y="-60.000" type="dead_end" radius="0"/>
    <node id="n_mp" x="0.000" y="0.000" type="priority" radius="0"/>
    <node id="n_acc_end" x="240.000" y="0.000" type="priority" radius="0"/>
    <node id="n_main_end" x="740.000" y="0.000" type="dead_end" radius="0"/>
</nodes>

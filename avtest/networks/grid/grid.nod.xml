<?xml version="1.0" encoding="UTF-8"?>
<!-- A 4 x 4 grid of priority junctions n<row><col> (row 0 north), 80 m apart; the SUT enters
     at the west (edge start) and leaves at the east (edge goal); the tester's loop (authority
     vehicles only) leaves n33 eastwards and comes back into n23 through p_se, p_e, p_ne. -->
<nodes>
    <node id="n00" x="0.00" y="240.00" type="priority"/>
    <node id="n01" x="80.00" y="240.00" type="priority"/>
    <node id="n02" x="160.00" y="240.00" type="priority"/>
    <node id="n03" x="240.00" y="240.00" type="priority"/>
    <node id="n10" x="0.00" y="160.00" type="priority"/>
    <node id="n11" x="80.00" y="160.00" type="priority"/>
    <node id="n12" x="160.00" y="160.00" type="priority"/>
    <node id="n13" x="240.00" y="160.00" type="priority"/>
    <node id="n20" x="0.00" y="80.00" type="priority"/>
    <node id="n21" x="80.00" y="80.00" type="priority"/>
    <node id="n22" x="160.00" y="80.00" type="priority"/>
    <node id="n23" x="240.00" y="80.00" type="priority"/>
    <node id="n30" x="0.00" y="0.00" type="priority"/>
    <node id="n31" x="80.00" y="0.00" type="priority"/>
    <node id="n32" x="160.00" y="0.00" type="priority"/>
    <node id="n33" x="240.00" y="0.00" type="priority"/>
    <node id="west" x="-80.00" y="240.00" type="dead_end"/>
    <node id="east" x="320.00" y="0.00" type="dead_end"/>
    <node id="p_se" x="280.00" y="10.00" type="priority"/>
    <node id="p_e" x="300.00" y="40.00" type="priority"/>
    <node id="p_ne" x="280.00" y="70.00" type="priority"/>
</nodes>

<?xml version="1.0" encoding="UTF-8"?>
<!-- A 4 x 4 grid of priority junctions n<row><col> (row 0 north), 80 m apart; the SUT enters
     at the west (edge start) and leaves at the east (edge goal); park_e ends the tester's
     dead-end parking spur. -->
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
    <node id="park_e" x="320.00" y="80.00" type="dead_end"/>
</nodes>

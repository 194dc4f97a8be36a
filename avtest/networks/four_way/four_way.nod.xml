<?xml version="1.0" encoding="UTF-8"?>
<!-- four_way: an all-way stop at c = (0, 0) with four 100 m approaches. -->
<nodes>
    <node id="c" x="0.00" y="0.00" type="allway_stop"/>
    <node id="north" x="0.00" y="100.00" type="priority"/>
    <node id="east" x="100.00" y="0.00" type="priority"/>
    <node id="south" x="0.00" y="-100.00" type="priority"/>
    <node id="west" x="-100.00" y="0.00" type="priority"/>
</nodes>

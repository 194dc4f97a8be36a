<?xml version="1.0" encoding="UTF-8"?>
<!-- crosswalk: a straight 120 m road (x from 0 to 120) with a zebra crossing at x = 80. -->
<nodes>
    <node id="west" x="0.00" y="0.00" type="priority"/>
    <node id="cw" x="80.00" y="0.00" type="priority"/>
    <node id="east" x="120.00" y="0.00" type="priority"/>
</nodes>

<?xml version="1.0" encoding="UTF-8"?>
<!-- two_lane: a straight 200 m road from x = 0 to x = 200. -->
<nodes>
    <node id="start" x="0.00" y="0.00" type="priority"/>
    <node id="end" x="200.00" y="0.00" type="priority"/>
</nodes>

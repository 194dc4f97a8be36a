<?xml version="1.0" encoding="UTF-8"?>
<!-- Two lanes in the travel direction: road_0 (right) and road_1 (left); lane changes allowed. -->
<edges>
    <edge id="road" from="start" to="end" numLanes="2" speed="13.89"/>
</edges>

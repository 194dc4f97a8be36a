<?xml version="1.0" encoding="UTF-8"?>
<!-- The through road (priority 2) has the right of way over the side road (priority 1). One lane
     per direction; every turn is allowed, including the left turns south_in -> west_out and
     east_in -> south_out. -->
<edges>
    <edge id="west_in" from="west" to="c" numLanes="1" speed="13.89" priority="2"/>
    <edge id="west_out" from="c" to="west" numLanes="1" speed="13.89" priority="2"/>
    <edge id="east_in" from="east" to="c" numLanes="1" speed="13.89" priority="2"/>
    <edge id="east_out" from="c" to="east" numLanes="1" speed="13.89" priority="2"/>
    <edge id="south_in" from="south" to="c" numLanes="1" speed="13.89" priority="1"/>
    <edge id="south_out" from="c" to="south" numLanes="1" speed="13.89" priority="1"/>
</edges>

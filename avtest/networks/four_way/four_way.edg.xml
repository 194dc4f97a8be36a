<?xml version="1.0" encoding="UTF-8"?>
<!-- Each arm: <arm>_in towards c and <arm>_out away from it; one lane per direction (lane 1)
     and a 2 m sidewalk (lane 0). -->
<edges>
    <edge id="north_in" from="north" to="c" numLanes="1" speed="13.89" sidewalkWidth="2.00"/>
    <edge id="north_out" from="c" to="north" numLanes="1" speed="13.89" sidewalkWidth="2.00"/>
    <edge id="east_in" from="east" to="c" numLanes="1" speed="13.89" sidewalkWidth="2.00"/>
    <edge id="east_out" from="c" to="east" numLanes="1" speed="13.89" sidewalkWidth="2.00"/>
    <edge id="south_in" from="south" to="c" numLanes="1" speed="13.89" sidewalkWidth="2.00"/>
    <edge id="south_out" from="c" to="south" numLanes="1" speed="13.89" sidewalkWidth="2.00"/>
    <edge id="west_in" from="west" to="c" numLanes="1" speed="13.89" sidewalkWidth="2.00"/>
    <edge id="west_out" from="c" to="west" numLanes="1" speed="13.89" sidewalkWidth="2.00"/>
</edges>

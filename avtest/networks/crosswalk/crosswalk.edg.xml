<?xml version="1.0" encoding="UTF-8"?>
<!-- One lane per direction (lane 1) and a 2 m sidewalk on each side (lane 0). The road is split
     at the crossing node cw: eastbound east_1 (before the crossing) then east_2. -->
<edges>
    <edge id="east_1" from="west" to="cw" numLanes="1" speed="13.89" sidewalkWidth="2.00"/>
    <edge id="east_2" from="cw" to="east" numLanes="1" speed="13.89" sidewalkWidth="2.00"/>
    <edge id="west_1" from="east" to="cw" numLanes="1" speed="13.89" sidewalkWidth="2.00"/>
    <edge id="west_2" from="cw" to="west" numLanes="1" speed="13.89" sidewalkWidth="2.00"/>
</edges>

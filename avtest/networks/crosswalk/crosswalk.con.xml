<?xml version="1.0" encoding="UTF-8"?>
<!-- The zebra crossing over both lanes at cw; pedestrians have priority (vehicles must yield).
     netconvert names it :cw_c0. -->
<connections>
    <crossing node="cw" edges="east_1 west_2" priority="true"/>
</connections>

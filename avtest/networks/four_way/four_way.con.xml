<?xml version="1.0" encoding="UTF-8"?>
<!-- A crossing on every arm, pedestrians with priority. -->
<connections>
    <crossing node="c" edges="north_in north_out" priority="true"/>
    <crossing node="c" edges="east_in east_out" priority="true"/>
    <crossing node="c" edges="south_in south_out" priority="true"/>
    <crossing node="c" edges="west_in west_out" priority="true"/>
</connections>

<?xml version="1.0" encoding="UTF-8"?>
<!-- Grid edges <from>_<to> (one lane each way); avtest.labels: the propositions of an edge
     (avtest/synthesis/road_network.py); avtest.park: the tester's loop (allow="authority": the SUT's
     class may not drive there), not states of the SUT;
     avtest.closable: the test harness H is the connections into these edges (road works). -->
<edges>
    <edge id="start" from="west" to="n00" numLanes="1" speed="13.89"/>
    <edge id="goal" from="n33" to="east" numLanes="1" speed="13.89"/>
    <edge id="n00_n01" from="n00" to="n01" numLanes="1" speed="13.89">
        <param key="avtest.closable" value="true"/>
    </edge>
    <edge id="n00_n10" from="n00" to="n10" numLanes="1" speed="13.89"/>
    <edge id="n01_n02" from="n01" to="n02" numLanes="1" speed="13.89"/>
    <edge id="n01_n11" from="n01" to="n11" numLanes="1" speed="13.89"/>
    <edge id="n01_n00" from="n01" to="n00" numLanes="1" speed="13.89"/>
    <edge id="n02_n03" from="n02" to="n03" numLanes="1" speed="13.89"/>
    <edge id="n02_n12" from="n02" to="n12" numLanes="1" speed="13.89"/>
    <edge id="n02_n01" from="n02" to="n01" numLanes="1" speed="13.89"/>
    <edge id="n03_n13" from="n03" to="n13" numLanes="1" speed="13.89"/>
    <edge id="n03_n02" from="n03" to="n02" numLanes="1" speed="13.89"/>
    <edge id="n10_n11" from="n10" to="n11" numLanes="1" speed="13.89"/>
    <edge id="n10_n20" from="n10" to="n20" numLanes="1" speed="13.89">
        <param key="avtest.closable" value="true"/>
    </edge>
    <edge id="n10_n00" from="n10" to="n00" numLanes="1" speed="13.89"/>
    <edge id="n11_n12" from="n11" to="n12" numLanes="1" speed="13.89">
        <param key="avtest.labels" value="school_zone"/>
    </edge>
    <edge id="n11_n21" from="n11" to="n21" numLanes="1" speed="13.89">
        <param key="avtest.closable" value="true"/>
    </edge>
    <edge id="n11_n10" from="n11" to="n10" numLanes="1" speed="13.89"/>
    <edge id="n11_n01" from="n11" to="n01" numLanes="1" speed="13.89">
        <param key="avtest.closable" value="true"/>
    </edge>
    <edge id="n12_n13" from="n12" to="n13" numLanes="1" speed="13.89"/>
    <edge id="n12_n22" from="n12" to="n22" numLanes="1" speed="13.89"/>
    <edge id="n12_n11" from="n12" to="n11" numLanes="1" speed="13.89"/>
    <edge id="n12_n02" from="n12" to="n02" numLanes="1" speed="13.89"/>
    <edge id="n13_n23" from="n13" to="n23" numLanes="1" speed="13.89"/>
    <edge id="n13_n12" from="n13" to="n12" numLanes="1" speed="13.89"/>
    <edge id="n13_n03" from="n13" to="n03" numLanes="1" speed="13.89"/>
    <edge id="n20_n21" from="n20" to="n21" numLanes="1" speed="13.89"/>
    <edge id="n20_n30" from="n20" to="n30" numLanes="1" speed="13.89"/>
    <edge id="n20_n10" from="n20" to="n10" numLanes="1" speed="13.89"/>
    <edge id="n21_n22" from="n21" to="n22" numLanes="1" speed="13.89"/>
    <edge id="n21_n31" from="n21" to="n31" numLanes="1" speed="13.89"/>
    <edge id="n21_n20" from="n21" to="n20" numLanes="1" speed="13.89"/>
    <edge id="n21_n11" from="n21" to="n11" numLanes="1" speed="13.89"/>
    <edge id="n22_n23" from="n22" to="n23" numLanes="1" speed="13.89"/>
    <edge id="n22_n32" from="n22" to="n32" numLanes="1" speed="13.89">
        <param key="avtest.labels" value="work_zone"/>
    </edge>
    <edge id="n22_n21" from="n22" to="n21" numLanes="1" speed="13.89"/>
    <edge id="n22_n12" from="n22" to="n12" numLanes="1" speed="13.89"/>
    <edge id="n23_n33" from="n23" to="n33" numLanes="1" speed="13.89">
        <param key="avtest.closable" value="true"/>
    </edge>
    <edge id="n23_n22" from="n23" to="n22" numLanes="1" speed="13.89"/>
    <edge id="n23_n13" from="n23" to="n13" numLanes="1" speed="13.89"/>
    <edge id="n30_n31" from="n30" to="n31" numLanes="1" speed="13.89"/>
    <edge id="n30_n20" from="n30" to="n20" numLanes="1" speed="13.89"/>
    <edge id="n31_n32" from="n31" to="n32" numLanes="1" speed="13.89">
        <param key="avtest.closable" value="true"/>
    </edge>
    <edge id="n31_n30" from="n31" to="n30" numLanes="1" speed="13.89"/>
    <edge id="n31_n21" from="n31" to="n21" numLanes="1" speed="13.89"/>
    <edge id="n32_n33" from="n32" to="n33" numLanes="1" speed="13.89"/>
    <edge id="n32_n31" from="n32" to="n31" numLanes="1" speed="13.89"/>
    <edge id="n32_n22" from="n32" to="n22" numLanes="1" speed="13.89"/>
    <edge id="n33_n32" from="n33" to="n32" numLanes="1" speed="13.89"/>
    <edge id="n33_n23" from="n33" to="n23" numLanes="1" speed="13.89"/>
    <edge id="park_out" from="n33" to="p_se" numLanes="1" speed="13.89" allow="authority">
        <param key="avtest.park" value="true"/>
    </edge>
    <edge id="park_se" from="p_se" to="p_e" numLanes="1" speed="13.89" allow="authority">
        <param key="avtest.park" value="true"/>
    </edge>
    <edge id="park_ne" from="p_e" to="p_ne" numLanes="1" speed="13.89" allow="authority">
        <param key="avtest.park" value="true"/>
    </edge>
    <edge id="park_east" from="p_ne" to="n23" numLanes="1" speed="13.89" allow="authority">
        <param key="avtest.park" value="true"/>
    </edge>
</edges>

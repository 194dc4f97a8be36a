<?xml version="1.0" encoding="UTF-8"?>
<!-- t_junction: a west-east through road with a side road from the south, meeting at c = (0, 0); the side road has a stop sign (priority_stop).
     Each arm is 100 m long. -->
<nodes>
    <node id="c" x="0.00" y="0.00" type="priority_stop"/>
    <node id="west" x="-100.00" y="0.00" type="priority"/>
    <node id="east" x="100.00" y="0.00" type="priority"/>
    <node id="south" x="0.00" y="-100.00" type="priority"/>
</nodes>

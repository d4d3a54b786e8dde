<?xml version="1.0" encoding="UTF-8"?>
<nodes>
    <node id="n0" x="0.0000" y="0.0000" type="priority"/>
    <node id="n1" x="397.0496" y="25.4557" type="priority"/>
    <node id="n2" x="153.1166" y="203.8887" type="priority"/>
</nodes>

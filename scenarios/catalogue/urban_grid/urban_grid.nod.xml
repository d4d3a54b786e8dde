<?xml version="1.0" encoding="UTF-8"?>
<nodes>
    <node id="j00" x="0.0000" y="0.0000" type="priority"/>
    <node id="j01" x="0.0000" y="100.0000" type="priority"/>
    <node id="j02" x="0.0000" y="200.0000" type="priority"/>
    <node id="j03" x="0.0000" y="300.0000" type="priority"/>
    <node id="j10" x="100.0000" y="0.0000" type="priority"/>
    <node id="j11" x="100.0000" y="100.0000" type="priority"/>
    <node id="j12" x="100.0000" y="200.0000" type="priority"/>
    <node id="j13" x="100.0000" y="300.0000" type="priority"/>
    <node id="j20" x="200.0000" y="0.0000" type="priority"/>
    <node id="j21" x="200.0000" y="100.0000" type="priority"/>
    <node id="j22" x="200.0000" y="200.0000" type="priority"/>
    <node id="j23" x="200.0000" y="300.0000" type="priority"/>
    <node id="j30" x="300.0000" y="0.0000" type="priority"/>
    <node id="j31" x="300.0000" y="100.0000" type="priority"/>
    <node id="j32" x="300.0000" y="200.0000" type="priority"/>
    <node id="j33" x="300.0000" y="300.0000" type="priority"/>
</nodes>

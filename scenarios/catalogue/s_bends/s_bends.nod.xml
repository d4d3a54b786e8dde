<?xml version="1.0" encoding="UTF-8"?>
<nodes>
    <node id="n0" x="0.0000" y="0.0000" type="priority"/>
    <node id="n1" x="199.8739" y="137.7311" type="priority"/>
    <node id="n2" x="406.1695" y="270.0487" type="priority"/>
    <node id="n3" x="617.6476" y="390.4690" type="priority"/>
</nodes>

<?xml version="1.0" encoding="UTF-8"?>
<nodes>
    <node id="n0" x="0.0000" y="0.0000" type="priority"/>
    <node id="n1" x="-24.5280" y="68.9165" type="priority"/>
    <node id="n2" x="-21.5842" y="136.7263" type="priority"/>
    <node id="n3" x="-25.0000" y="196.8158" type="priority"/>
</nodes>

<?xml version="1.0" encoding="UTF-8"?>
<routes>
    <vType id="background" length="4.50" width="1.80" maxSpeed="13.90" accel="2.6" decel="4.5" sigma="0.5" speedFactor="normc(1.0,0.1,0.8,1.2)"/>
    <route id="loop0" edges="e0 e1 e2 e3 e4 e5 e6 e7 e8 e9 e10 e11 e12 e13 e14 e15 e16 e17 e18 e19 e20 e21 e22 e23 e24 e25 e26 e27 e28 e29 e30 e31 e32 e33 e34 e35" repeat="10"/>
    <route id="loop2" edges="e2 e3 e4 e5 e6 e7 e8 e9 e10 e11 e12 e13 e14 e15 e16 e17 e18 e19 e20 e21 e22 e23 e24 e25 e26 e27 e28 e29 e30 e31 e32 e33 e34 e35 e0 e1" repeat="10"/>
    <route id="loop4" edges="e4 e5 e6 e7 e8 e9 e10 e11 e12 e13 e14 e15 e16 e17 e18 e19 e20 e21 e22 e23 e24 e25 e26 e27 e28 e29 e30 e31 e32 e33 e34 e35 e0 e1 e2 e3" repeat="10"/>
    <route id="loop6" edges="e6 e7 e8 e9 e10 e11 e12 e13 e14 e15 e16 e17 e18 e19 e20 e21 e22 e23 e24 e25 e26 e27 e28 e29 e30 e31 e32 e33 e34 e35 e0 e1 e2 e3 e4 e5" repeat="10"/>
    <route id="loop9" edges="e9 e10 e11 e12 e13 e14 e15 e16 e17 e18 e19 e20 e21 e22 e23 e24 e25 e26 e27 e28 e29 e30 e31 e32 e33 e34 e35 e0 e1 e2 e3 e4 e5 e6 e7 e8" repeat="10"/>
    <route id="loop11" edges="e11 e12 e13 e14 e15 e16 e17 e18 e19 e20 e21 e22 e23 e24 e25 e26 e27 e28 e29 e30 e31 e32 e33 e34 e35 e0 e1 e2 e3 e4 e5 e6 e7 e8 e9 e10" repeat="10"/>
    <route id="loop13" edges="e13 e14 e15 e16 e17 e18 e19 e20 e21 e22 e23 e24 e25 e26 e27 e28 e29 e30 e31 e32 e33 e34 e35 e0 e1 e2 e3 e4 e5 e6 e7 e8 e9 e10 e11 e12" repeat="10"/>
    <route id="loop15" edges="e15 e16 e17 e18 e19 e20 e21 e22 e23 e24 e25 e26 e27 e28 e29 e30 e31 e32 e33 e34 e35 e0 e1 e2 e3 e4 e5 e6 e7 e8 e9 e10 e11 e12 e13 e14" repeat="10"/>
    <route id="loop18" edges="e18 e19 e20 e21 e22 e23 e24 e25 e26 e27 e28 e29 e30 e31 e32 e33 e34 e35 e0 e1 e2 e3 e4 e5 e6 e7 e8 e9 e10 e11 e12 e13 e14 e15 e16 e17" repeat="10"/>
    <route id="loop20" edges="e20 e21 e22 e23 e24 e25 e26 e27 e28 e29 e30 e31 e32 e33 e34 e35 e0 e1 e2 e3 e4 e5 e6 e7 e8 e9 e10 e11 e12 e13 e14 e15 e16 e17 e18 e19" repeat="10"/>
    <route id="loop22" edges="e22 e23 e24 e25 e26 e27 e28 e29 e30 e31 e32 e33 e34 e35 e0 e1 e2 e3 e4 e5 e6 e7 e8 e9 e10 e11 e12 e13 e14 e15 e16 e17 e18 e19 e20 e21" repeat="10"/>
    <route id="loop24" edges="e24 e25 e26 e27 e28 e29 e30 e31 e32 e33 e34 e35 e0 e1 e2 e3 e4 e5 e6 e7 e8 e9 e10 e11 e12 e13 e14 e15 e16 e17 e18 e19 e20 e21 e22 e23" repeat="10"/>
    <route id="loop27" edges="e27 e28 e29 e30 e31 e32 e33 e34 e35 e0 e1 e2 e3 e4 e5 e6 e7 e8 e9 e10 e11 e12 e13 e14 e15 e16 e17 e18 e19 e20 e21 e22 e23 e24 e25 e26" repeat="10"/>
    <route id="loop29" edges="e29 e30 e31 e32 e33 e34 e35 e0 e1 e2 e3 e4 e5 e6 e7 e8 e9 e10 e11 e12 e13 e14 e15 e16 e17 e18 e19 e20 e21 e22 e23 e24 e25 e26 e27 e28" repeat="10"/>
    <route id="loop31" edges="e31 e32 e33 e34 e35 e0 e1 e2 e3 e4 e5 e6 e7 e8 e9 e10 e11 e12 e13 e14 e15 e16 e17 e18 e19 e20 e21 e22 e23 e24 e25 e26 e27 e28 e29 e30" repeat="10"/>
    <route id="loop33" edges="e33 e34 e35 e0 e1 e2 e3 e4 e5 e6 e7 e8 e9 e10 e11 e12 e13 e14 e15 e16 e17 e18 e19 e20 e21 e22 e23 e24 e25 e26 e27 e28 e29 e30 e31 e32" repeat="10"/>
    <vehicle id="bg0" type="background" route="loop0" depart="0" departPos="random_free" departLane="random" departSpeed="desired"/>
    <vehicle id="bg1" type="background" route="loop2" depart="0" departPos="random_free" departLane="random" departSpeed="desired"/>
    <vehicle id="bg2" type="background" route="loop4" depart="0" departPos="random_free" departLane="random" departSpeed="desired"/>
    <vehicle id="bg3" type="background" route="loop6" depart="0" departPos="random_free" departLane="random" departSpeed="desired"/>
    <vehicle id="bg4" type="background" route="loop9" depart="0" departPos="random_free" departLane="random" departSpeed="desired"/>
    <vehicle id="bg5" type="background" route="loop11" depart="0" departPos="random_free" departLane="random" departSpeed="desired"/>
    <vehicle id="bg6" type="background" route="loop13" depart="0" departPos="random_free" departLane="random" departSpeed="desired"/>
    <vehicle id="bg7" type="background" route="loop15" depart="0" departPos="random_free" departLane="random" departSpeed="desired"/>
    <vehicle id="bg8" type="background" route="loop18" depart="0" departPos="random_free" departLane="random" departSpeed="desired"/>
    <vehicle id="bg9" type="background" route="loop20" depart="0" departPos="random_free" departLane="random" departSpeed="desired"/>
    <vehicle id="bg10" type="background" route="loop22" depart="0" departPos="random_free" departLane="random" departSpeed="desired"/>
    <vehicle id="bg11" type="background" route="loop24" depart="0" departPos="random_free" departLane="random" departSpeed="desired"/>
    <vehicle id="bg12" type="background" route="loop27" depart="0" departPos="random_free" departLane="random" departSpeed="desired"/>
    <vehicle id="bg13" type="background" route="loop29" depart="0" departPos="random_free" departLane="random" departSpeed="desired"/>
    <vehicle id="bg14" type="background" route="loop31" depart="0" departPos="random_free" departLane="random" departSpeed="desired"/>
    <vehicle id="bg15" type="background" route="loop33" depart="0" departPos="random_free" departLane="random" departSpeed="desired"/>
</routes>

<?xml version='1.0' encoding='UTF-8'?>
<!-- PlotJuggler layout for compressor_vib_ros bags (File -> Load layout, then load a bag's .mcap).
     Curve names follow PlotJuggler's ROS 2 parser: topic, then the field path with '/';
     sensor_msgs/JointState fields under the joint's name (/shaft/state/crankshaft/velocity).
     Units: acceleration m/s^2, displacement m, speed rad/s, torque N m, line frequency Hz.
     test/tools/test_layouts.py checks every curve against a real bag. -->
<root>
 <tabbed_widget name="Main Window" parent="main_window">
  <Tab tab_name="vibration" containers="1">
   <Container>
    <DockSplitter orientation="-" sizes="0.5;0.5" count="2">
     <DockArea name="housing acceleration [m/s^2]">
      <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
       <range top="1" left="0" right="1" bottom="-1"/>
       <limitY/>
       <curve name="/housing/imu/linear_acceleration/x" color="#1f77b4"/>
       <curve name="/housing/imu/linear_acceleration/y" color="#d62728"/>
       <curve name="/housing/imu/linear_acceleration/z" color="#1ac938"/>
      </plot>
     </DockArea>
     <DockArea name="housing displacement [m]">
      <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
       <range top="1" left="0" right="1" bottom="-1"/>
       <limitY/>
       <curve name="/housing/displacement/point/x" color="#1f77b4"/>
       <curve name="/housing/displacement/point/y" color="#d62728"/>
       <curve name="/housing/displacement/point/z" color="#1ac938"/>
      </plot>
     </DockArea>
    </DockSplitter>
   </Container>
  </Tab>
  <Tab tab_name="shaft and commands" containers="1">
   <Container>
    <DockSplitter orientation="-" sizes="0.333;0.333;0.334" count="3">
     <DockArea name="shaft speed [rad/s]">
      <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
       <range top="1" left="0" right="1" bottom="-1"/>
       <limitY/>
       <curve name="/shaft/state/crankshaft/velocity" color="#1f77b4"/>
      </plot>
     </DockArea>
     <DockArea name="motor torque [N m]">
      <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
       <range top="1" left="0" right="1" bottom="-1"/>
       <limitY/>
       <curve name="/shaft/state/crankshaft/effort" color="#d62728"/>
      </plot>
     </DockArea>
     <DockArea name="commands: motor on/off, line frequency [Hz]">
      <plot mode="TimeSeries" style="Steps" flip_x="false" flip_y="false">
       <range top="1" left="0" right="1" bottom="-1"/>
       <limitY/>
       <curve name="/motor/enable/data" color="#ff7f0e"/>
       <curve name="/line/frequency/data" color="#9467bd"/>
      </plot>
     </DockArea>
    </DockSplitter>
   </Container>
  </Tab>
  <currentTabIndex index="0"/>
 </tabbed_widget>
 <use_relative_time_offset enabled="1"/>
 <Plugins>
  <plugin ID="DataLoad MCAP"/>
 </Plugins>
 <previouslyLoaded_Datafiles/>
 <customMathEquations/>
 <snippets/>
</root>

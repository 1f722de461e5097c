<?xml version="1.0"?>
<package format="2">
  <name>drake_slide</name>
  <version>0.1.0</version>
  <description>Models of the simulated ERIN testbed: WAM, pinch gripper, laminar object, Allegro fingers.</description>
  <maintainer email="drake-slide@example.org">drake_slide developers</maintainer>
  <license>BSD-3-Clause</license>
</package>

<?xml version="1.0" encoding="UTF-8" standalone="no" ?>
<package format="1" xmlns="https://wiki.freecad.org/Package_Metadata">
  <name>QuadPatch</name>
  <description>Turns a triangle mesh into quadrangulated patches and those into B-spline CAD surfaces (one face per patch, sewn into a shell or solid) that export to STEP/IGES.</description>
  <version>0.1.0</version>
  <date>2026-12-12</date>
  <maintainer email="quadpatch@example.org">QuadPatch team</maintainer>
  <license>LGPL-2.1-or-later</license>
  <icon>resources/icons/QuadPatch.svg</icon>
  <freecadmin>0.20.0</freecadmin>
  <depend type="python">numpy</depend>
  <tag>mesh</tag>
  <tag>reverse engineering</tag>
  <tag>B-spline</tag>
  <content>
    <workbench>
      <name>QuadPatch</name>
      <classname>QuadPatchWorkbench</classname>
      <subdirectory>./</subdirectory>
      <icon>resources/icons/QuadPatch.svg</icon>
    </workbench>
  </content>
</package>

"""Real mesh files written by tests: a textured COLLADA quad, a PNG, and a URDF using them.

The COLLADA file is a valid 1.4.1 document (Pinocchio's loader, assimp through coal, and the
three.js ColladaLoader of the viewer all read it): one square of side 0.1 m with texture
coordinates and a Phong effect whose diffuse colour samples the image ``texture``, whose
``<init_from>`` is the reference given.
"""

from __future__ import annotations

import struct
import zlib
from pathlib import Path


def png_bytes(width: int = 2, height: int = 2, rgb: tuple[int, int, int] = (200, 40, 40)) -> bytes:
    """A valid RGB PNG image of one colour."""

    def chunk(kind: bytes, payload: bytes) -> bytes:
        body = kind + payload
        return struct.pack(">I", len(payload)) + body + struct.pack(">I", zlib.crc32(body))

    row = b"\x00" + bytes(rgb) * width
    header = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
    return (
        b"\x89PNG\r\n\x1a\n"
        + chunk(b"IHDR", header)
        + chunk(b"IDAT", zlib.compress(row * height))
        + chunk(b"IEND", b"")
    )


def textured_dae(texture_reference: str, x0: float = 0.0) -> str:
    """A COLLADA 1.4.1 textured square whose image ``<init_from>`` is ``texture_reference``.

    The square spans [x0, x0 + 0.1] × [0, 0.1] m in z = 0.
    """
    a, b = x0, x0 + 0.1
    return f"""<?xml version="1.0" encoding="utf-8"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
  <asset><unit name="meter" meter="1"/><up_axis>Z_UP</up_axis></asset>
  <library_images>
    <image id="texture" name="texture"><init_from>{texture_reference}</init_from></image>
  </library_images>
  <library_effects>
    <effect id="effect">
      <profile_COMMON>
        <newparam sid="surface"><surface type="2D"><init_from>texture</init_from></surface>
        </newparam>
        <newparam sid="sampler"><sampler2D><source>surface</source></sampler2D></newparam>
        <technique sid="common">
          <phong><diffuse><texture texture="sampler" texcoord="UVMap"/></diffuse></phong>
        </technique>
      </profile_COMMON>
    </effect>
  </library_effects>
  <library_materials>
    <material id="material" name="material"><instance_effect url="#effect"/></material>
  </library_materials>
  <library_geometries>
    <geometry id="square" name="square">
      <mesh>
        <source id="positions">
          <float_array id="positions-array" count="12">
            {a} 0 0 {b} 0 0 {b} 0.1 0 {a} 0.1 0</float_array>
          <technique_common><accessor source="#positions-array" count="4" stride="3">
            <param name="X" type="float"/><param name="Y" type="float"/>
            <param name="Z" type="float"/>
          </accessor></technique_common>
        </source>
        <source id="uvs">
          <float_array id="uvs-array" count="8">0 0 1 0 1 1 0 1</float_array>
          <technique_common><accessor source="#uvs-array" count="4" stride="2">
            <param name="S" type="float"/><param name="T" type="float"/>
          </accessor></technique_common>
        </source>
        <vertices id="vertices"><input semantic="POSITION" source="#positions"/></vertices>
        <triangles material="material" count="2">
          <input semantic="VERTEX" source="#vertices" offset="0"/>
          <input semantic="TEXCOORD" source="#uvs" offset="1" set="0"/>
          <p>0 0 1 1 2 2 0 0 2 2 3 3</p>
        </triangles>
      </mesh>
    </geometry>
  </library_geometries>
  <library_visual_scenes>
    <visual_scene id="scene" name="scene">
      <node id="node" name="node">
        <instance_geometry url="#square">
          <bind_material><technique_common>
            <instance_material symbol="material" target="#material">
              <bind_vertex_input semantic="UVMap" input_semantic="TEXCOORD" input_set="0"/>
            </instance_material>
          </technique_common></bind_material>
        </instance_geometry>
      </node>
    </visual_scene>
  </library_visual_scenes>
  <scene><instance_visual_scene url="#scene"/></scene>
</COLLADA>
"""


def one_link_urdf(visual_meshes: list[str], collision_mesh: str | None = None) -> str:
    """A one-joint URDF whose link carries one ``<visual>`` per mesh filename given."""
    visuals = "".join(
        f'<visual><geometry><mesh filename="{name}"/></geometry></visual>' for name in visual_meshes
    )
    collision = (
        f'<collision><geometry><mesh filename="{collision_mesh}"/></geometry></collision>'
        if collision_mesh is not None
        else ""
    )
    return f"""<?xml version="1.0"?>
<robot name="textured">
  <link name="base_link"/>
  <joint name="joint1" type="revolute">
    <parent link="base_link"/><child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="10" velocity="5"/>
  </joint>
  <link name="link1">
    <inertial><origin xyz="0.1 0 0"/><mass value="1"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
    {visuals}{collision}
  </link>
  <joint name="tip_joint" type="fixed">
    <parent link="link1"/><child link="tip"/><origin xyz="0.2 0 0"/>
  </joint>
  <link name="tip"/>
</robot>
"""


def write(path: Path, content: str | bytes) -> Path:
    """Write ``content`` to ``path`` (parents created); return the path."""
    path.parent.mkdir(parents=True, exist_ok=True)
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        path.write_text(content, encoding="utf-8")
    return path

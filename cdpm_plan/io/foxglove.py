"""The Foxglove message schemas cdpm writes as JSON (foxglove.SceneUpdate, foxglove.FrameTransform), described once.

FIELDS lists every field of each message in Foxglove's order (tests compare it with Foxglove's own protobuf
definitions, package foxglove-schemas-protobuf); `json_schema(name)` turns it into the JSON Schema stored in the
MCAP file beside the messages, as Foxglove's JSON encoding defines it: every field required, times as
{sec, nsec}, enums as integers, bytes as base64 text.
"""
from __future__ import annotations

# kind: a message name of FIELDS, "time"/"duration" ({sec, nsec}), or a scalar type below; "[]" marks repeated
_V3 = [("x", "double"), ("y", "double"), ("z", "double")]
FIELDS: dict[str, list[tuple[str, str]]] = {
    "foxglove.Vector3": _V3,
    "foxglove.Point3": _V3,
    "foxglove.Quaternion": [("x", "double"), ("y", "double"), ("z", "double"), ("w", "double")],
    "foxglove.Color": [("r", "double"), ("g", "double"), ("b", "double"), ("a", "double")],
    "foxglove.Pose": [("position", "foxglove.Vector3"), ("orientation", "foxglove.Quaternion")],
    "foxglove.KeyValuePair": [("key", "string"), ("value", "string")],
    "foxglove.ArrowPrimitive": [("pose", "foxglove.Pose"), ("shaft_length", "double"), ("shaft_diameter", "double"),
                                ("head_length", "double"), ("head_diameter", "double"), ("color", "foxglove.Color")],
    "foxglove.CubePrimitive": [("pose", "foxglove.Pose"), ("size", "foxglove.Vector3"), ("color", "foxglove.Color")],
    "foxglove.SpherePrimitive": [("pose", "foxglove.Pose"), ("size", "foxglove.Vector3"),
                                 ("color", "foxglove.Color")],
    "foxglove.CylinderPrimitive": [("pose", "foxglove.Pose"), ("size", "foxglove.Vector3"),
                                   ("bottom_scale", "double"), ("top_scale", "double"), ("color", "foxglove.Color")],
    "foxglove.LinePrimitive": [("type", "enum:LINE_STRIP,LINE_LOOP,LINE_LIST"), ("pose", "foxglove.Pose"),
                               ("thickness", "double"), ("scale_invariant", "bool"),
                               ("points", "foxglove.Point3[]"), ("color", "foxglove.Color"),
                               ("colors", "foxglove.Color[]"), ("indices", "uint32[]")],
    "foxglove.TriangleListPrimitive": [("pose", "foxglove.Pose"), ("points", "foxglove.Point3[]"),
                                       ("color", "foxglove.Color"), ("colors", "foxglove.Color[]"),
                                       ("indices", "uint32[]")],
    "foxglove.TextPrimitive": [("pose", "foxglove.Pose"), ("billboard", "bool"), ("font_size", "double"),
                               ("scale_invariant", "bool"), ("color", "foxglove.Color"), ("text", "string")],
    "foxglove.ModelPrimitive": [("pose", "foxglove.Pose"), ("scale", "foxglove.Vector3"),
                                ("color", "foxglove.Color"), ("override_color", "bool"), ("url", "string"),
                                ("media_type", "string"), ("data", "bytes")],
    "foxglove.SceneEntity": [("timestamp", "time"), ("frame_id", "string"), ("id", "string"),
                             ("lifetime", "duration"), ("frame_locked", "bool"),
                             ("metadata", "foxglove.KeyValuePair[]"), ("arrows", "foxglove.ArrowPrimitive[]"),
                             ("cubes", "foxglove.CubePrimitive[]"), ("spheres", "foxglove.SpherePrimitive[]"),
                             ("cylinders", "foxglove.CylinderPrimitive[]"), ("lines", "foxglove.LinePrimitive[]"),
                             ("triangles", "foxglove.TriangleListPrimitive[]"),
                             ("texts", "foxglove.TextPrimitive[]"), ("models", "foxglove.ModelPrimitive[]")],
    "foxglove.SceneEntityDeletion": [("timestamp", "time"), ("type", "enum:MATCHING_ID,ALL"), ("id", "string")],
    "foxglove.SceneUpdate": [("deletions", "foxglove.SceneEntityDeletion[]"),
                             ("entities", "foxglove.SceneEntity[]")],
    "foxglove.FrameTransform": [("timestamp", "time"), ("parent_frame_id", "string"), ("child_frame_id", "string"),
                                ("translation", "foxglove.Vector3"), ("rotation", "foxglove.Quaternion")],
}

_SCALARS = {"double": {"type": "number"}, "bool": {"type": "boolean"}, "string": {"type": "string"},
            "uint32": {"type": "integer", "minimum": 0}, "bytes": {"type": "string", "contentEncoding": "base64"}}


def _kind_schema(kind: str) -> dict:
    if kind.endswith("[]"):
        return {"type": "array", "items": _kind_schema(kind[:-2])}
    if kind in ("time", "duration"):
        sec = {"type": "integer", "minimum": 0} if kind == "time" else {"type": "integer"}
        return {"type": "object", "title": kind, "properties": {
            "sec": sec, "nsec": {"type": "integer", "minimum": 0, "maximum": 999_999_999}}, "required": ["sec", "nsec"]}
    if kind.startswith("enum:"):
        return {"type": "integer", "oneOf": [{"title": n, "const": i} for i, n in enumerate(kind[5:].split(","))]}
    if kind in _SCALARS:
        return dict(_SCALARS[kind])
    return json_schema(kind)


def json_schema(name: str) -> dict:
    """The JSON Schema of Foxglove message `name` (e.g. "foxglove.SceneUpdate"), every field required."""
    fields = FIELDS[name]
    props = {f: _kind_schema(k) for f, k in fields}
    return {"title": name, "type": "object", "properties": props, "required": [f for f, _ in fields]}

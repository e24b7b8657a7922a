"""JSON Schemas of the MCAP channels: Foxglove's message types and camp-mujoco's own.

The ``foxglove.*`` schemas are written here from the field lists that Foxglove documents
(the MIT-licensed ``schemas/jsonschema/*.json`` of foxglove-sdk): same names, types,
enumerations and base64 marking, self-contained (no ``$ref``). Foxglove recognises a JSON
channel by the schema *name*; the body is for validation and for other readers.

`SCHEMAS` maps schema name -> schema dict; `schema_bytes(name)` is what goes into the MCAP.
"""

from __future__ import annotations

import json

__all__ = ["SCHEMAS", "schema_bytes", "FOXGLOVE_TYPES", "CAMP_TYPES", "NUMERIC_TYPE_FLOAT32"]

#: ``foxglove.NumericType`` value of a 32-bit float field.
NUMERIC_TYPE_FLOAT32 = 7


def _obj(title: str | None, description: str, properties: dict, required=None) -> dict:
    out = {"type": "object"}
    if title:
        out["title"] = title
    out["description"] = description
    out["properties"] = properties
    out["required"] = list(properties) if required is None else list(required)
    return out


def _num(description: str) -> dict:
    return {"type": "number", "description": description}


def _int(description: str, minimum: int | None = 0) -> dict:
    out = {"type": "integer", "description": description}
    if minimum is not None:
        out["minimum"] = minimum
    return out


def _str(description: str) -> dict:
    return {"type": "string", "description": description}


def _bool(description: str) -> dict:
    return {"type": "boolean", "description": description}


def _bytes(description: str) -> dict:
    return {"type": "string", "contentEncoding": "base64", "description": description}


def _array(items: dict, description: str) -> dict:
    return {"type": "array", "items": items, "description": description}


def _enum(title: str, description: str, values: list[tuple[str, int, str]]) -> dict:
    return {"title": title, "description": description,
            "oneOf": [{"title": t, "const": c, "description": d} for t, c, d in values]}


def _time(description: str) -> dict:
    return {"type": "object", "title": "time", "description": description,
            "properties": {"sec": {"type": "integer", "minimum": 0},
                           "nsec": {"type": "integer", "minimum": 0, "maximum": 999999999}},
            "required": ["sec", "nsec"]}


def _duration(description: str) -> dict:
    return {"type": "object", "title": "duration", "description": description,
            "properties": {"sec": {"type": "integer"},
                           "nsec": {"type": "integer", "minimum": 0, "maximum": 999999999}},
            "required": ["sec", "nsec"]}


def _vector3(description: str) -> dict:
    return _obj("foxglove.Vector3", description,
                {"x": _num("x coordinate length"), "y": _num("y coordinate length"),
                 "z": _num("z coordinate length")})


def _vector2(description: str) -> dict:
    return _obj("foxglove.Vector2", description,
                {"x": _num("x coordinate length"), "y": _num("y coordinate length")})


def _point3(description: str) -> dict:
    return _obj("foxglove.Point3", description,
                {"x": _num("x coordinate position"), "y": _num("y coordinate position"),
                 "z": _num("z coordinate position")})


def _quaternion(description: str) -> dict:
    return _obj("foxglove.Quaternion", description,
                {"x": _num("x value"), "y": _num("y value"), "z": _num("z value"),
                 "w": _num("w value")})


def _pose(description: str) -> dict:
    return _obj("foxglove.Pose", description,
                {"position": _vector3("Point denoting position in 3D space"),
                 "orientation": _quaternion("Quaternion denoting orientation in 3D space")})


def _color(description: str) -> dict:
    return _obj("foxglove.Color", description,
                {"r": _num("Red value between 0 and 1"), "g": _num("Green value between 0 and 1"),
                 "b": _num("Blue value between 0 and 1"), "a": _num("Alpha value between 0 and 1")})


def _scene_entity() -> dict:
    pose = _pose
    arrow = _obj("foxglove.ArrowPrimitive", "A primitive representing an arrow", {
        "pose": pose("Position of the arrow's tail and orientation of the arrow. Identity "
                     "orientation means the arrow points in the +x direction."),
        "shaft_length": _num("Length of the arrow shaft"),
        "shaft_diameter": _num("Diameter of the arrow shaft"),
        "head_length": _num("Length of the arrow head"),
        "head_diameter": _num("Diameter of the arrow head"),
        "color": _color("Color of the arrow")})
    cube = _obj("foxglove.CubePrimitive", "A primitive representing a cube or rectangular prism", {
        "pose": pose("Position of the center of the cube and orientation of the cube"),
        "size": _vector3("Size of the cube along each axis"),
        "color": _color("Color of the cube")})
    sphere = _obj("foxglove.SpherePrimitive", "A primitive representing a sphere or ellipsoid", {
        "pose": pose("Position of the center of the sphere and orientation of the sphere"),
        "size": _vector3("Size (diameter) of the sphere along each axis"),
        "color": _color("Color of the sphere")})
    cylinder = _obj("foxglove.CylinderPrimitive",
                    "A primitive representing a cylinder, elliptic cylinder, or truncated cone", {
                        "pose": pose("Position of the center of the cylinder and orientation of "
                                     "the cylinder. The flat face(s) are perpendicular to the "
                                     "z-axis."),
                        "size": _vector3("Size of the cylinder's bounding box"),
                        "bottom_scale": _num("0-1, ratio of the diameter of the cylinder's "
                                             "bottom face (min z) to the bottom of the bounding "
                                             "box"),
                        "top_scale": _num("0-1, ratio of the diameter of the cylinder's top "
                                          "face (max z) to the top of the bounding box"),
                        "color": _color("Color of the cylinder")})
    line = _obj("foxglove.LinePrimitive", "A primitive representing a series of points "
                "connected by lines", {
                    "type": _enum("foxglove.LineType", "Drawing primitive to use for lines", [
                        ("LINE_STRIP", 0, "Connected line segments: 0-1, 1-2, ..., (n-1)-n"),
                        ("LINE_LOOP", 1, "Closed polygon: 0-1, 1-2, ..., (n-1)-n, n-0"),
                        ("LINE_LIST", 2, "Individual line segments: 0-1, 2-3, 4-5, ...")]),
                    "pose": pose("Origin of lines relative to reference frame"),
                    "thickness": _num("Line thickness"),
                    "scale_invariant": _bool("Indicates whether `thickness` is a fixed size in "
                                             "screen pixels (true), or specified in world "
                                             "coordinates and scales with distance from the "
                                             "camera (false)"),
                    "points": _array(_point3("A point representing a position in 3D space"),
                                     "Points along the line"),
                    "color": _color("Solid color to use for the whole line. One of `color` or "
                                    "`colors` must be provided."),
                    "colors": _array(_color("A color in RGBA format"),
                                     "Per-point colors (if specified, must have the same length "
                                     "as `points`). One of `color` or `colors` must be "
                                     "provided."),
                    "indices": _array({"type": "integer", "minimum": 0},
                                      "Indices into the `points` and `colors` attribute arrays, "
                                      "which can be used to avoid duplicating attribute data.")})
    triangles = _obj("foxglove.TriangleListPrimitive", "A primitive representing a set of "
                     "triangles or a surface tiled by triangles", {
                         "pose": pose("Origin of triangles relative to reference frame"),
                         "points": _array(_point3("A point representing a position in 3D "
                                                  "space"), "Vertices to use for triangles, "
                                          "interpreted as a list of triples (0-1-2, 3-4-5, ...)"),
                         "color": _color("Solid color to use for the whole shape. One of "
                                         "`color` or `colors` must be provided."),
                         "colors": _array(_color("A color in RGBA format"), "Per-vertex colors "
                                          "(if specified, must have the same length as "
                                          "`points`)."),
                         "indices": _array({"type": "integer", "minimum": 0},
                                           "Indices into the `points` and `colors` attribute "
                                           "arrays")})
    text = _obj("foxglove.TextPrimitive", "A primitive representing a text label", {
        "pose": pose("Position of the center of the text box and orientation of the text. "
                     "Identity orientation means the text is oriented in the xy-plane and flows "
                     "from -x to +x."),
        "billboard": _bool("Whether the text should respect `pose.orientation` (false) or "
                           "always face the camera (true)"),
        "font_size": _num("Font size (height of one line of text)"),
        "scale_invariant": _bool("Indicates whether `font_size` is a fixed size in screen "
                                 "pixels (true), or specified in world coordinates and scales "
                                 "with distance from the camera (false)"),
        "color": _color("Color of the text"),
        "text": _str("Text")})
    model = _obj("foxglove.ModelPrimitive", "A primitive representing a 3D model file loaded "
                 "from an external URL or embedded data", {
                     "pose": pose("Origin of model relative to reference frame"),
                     "scale": _vector3("Scale factor to apply to the model along each axis"),
                     "color": _color("Solid color to use for the whole model if "
                                     "`override_color` is true."),
                     "override_color": _bool("Whether to use the color specified in `color` "
                                             "instead of any materials embedded in the "
                                             "original model."),
                     "url": _str("URL pointing to model file. One of `url` or `data` should be "
                                 "provided."),
                     "media_type": _str("[Media type](https://developer.mozilla.org/en-US/docs/"
                                        "Web/HTTP/Basics_of_HTTP/MIME_types) of embedded model "
                                        "(e.g. `model/gltf-binary`)."),
                     "data": _bytes("Embedded model. One of `url` or `data` should be provided.")})
    key_value = _obj("foxglove.KeyValuePair", "A key with its associated value",
                     {"key": _str("Key"), "value": _str("Value")})
    return _obj("foxglove.SceneEntity", "A visual element in a 3D scene. An entity may be "
                "composed of multiple primitives which all share the same frame of reference.", {
                    "timestamp": _time("Timestamp of the entity"),
                    "frame_id": _str("Frame of reference"),
                    "id": _str("Identifier for the entity. A entity will replace any prior "
                               "entity on the same topic with the same `id`."),
                    "lifetime": _duration("Length of time (relative to `timestamp`) after which "
                                          "the entity should be automatically removed. Zero "
                                          "value indicates the entity should remain visible "
                                          "until it is replaced or deleted."),
                    "frame_locked": _bool("Whether the entity should keep its location in the "
                                          "fixed frame (false) or follow the frame specified "
                                          "in `frame_id` as it moves relative to the fixed "
                                          "frame (true)"),
                    "metadata": _array(key_value, "Additional user-provided metadata "
                                       "associated with the entity. Keys must be unique."),
                    "arrows": _array(arrow, "Arrow primitives"),
                    "cubes": _array(cube, "Cube primitives"),
                    "spheres": _array(sphere, "Sphere primitives"),
                    "cylinders": _array(cylinder, "Cylinder primitives"),
                    "lines": _array(line, "Line primitives"),
                    "triangles": _array(triangles, "Triangle list primitives"),
                    "texts": _array(text, "Text primitives"),
                    "models": _array(model, "Model primitives")})


def _foxglove_schemas() -> dict[str, dict]:
    frame_transform = _obj("foxglove.FrameTransform",
                           "A transform between two reference frames in 3D space", {
                               "timestamp": _time("Timestamp of transform"),
                               "parent_frame_id": _str("Name of the parent frame"),
                               "child_frame_id": _str("Name of the child frame"),
                               "translation": _vector3("Translation component of the transform"),
                               "rotation": _quaternion("Rotation component of the transform")})
    pose_in_frame = _obj("foxglove.PoseInFrame",
                         "A timestamped pose for an object or reference frame in 3D space", {
                             "timestamp": _time("Timestamp of pose"),
                             "frame_id": _str("Frame of reference for pose position and "
                                              "orientation"),
                             "pose": _pose("Pose in 3D space")})
    poses_in_frame = _obj("foxglove.PosesInFrame",
                          "An array of timestamped poses for an object or reference frame in 3D "
                          "space", {
                              "timestamp": _time("Timestamp of pose"),
                              "frame_id": _str("Frame of reference for pose position and "
                                               "orientation"),
                              "poses": _array(_pose("A position and orientation for an object "
                                                    "or reference frame in 3D space"),
                                              "Poses in 3D space")})
    numeric = _enum("foxglove.NumericType", "Type of data in the field. Integers are stored "
                    "using little-endian byte order.", [
                        ("UNKNOWN", 0, "Unknown numeric type"),
                        ("UINT8", 1, "Unsigned 8-bit integer"), ("INT8", 2, "Signed 8-bit integer"),
                        ("UINT16", 3, "Unsigned 16-bit integer"),
                        ("INT16", 4, "Signed 16-bit integer"),
                        ("UINT32", 5, "Unsigned 32-bit integer"),
                        ("INT32", 6, "Signed 32-bit integer"),
                        ("FLOAT32", 7, "32-bit floating-point number"),
                        ("FLOAT64", 8, "64-bit floating-point number")])
    field = _obj("foxglove.PackedElementField",
                 "A field present within each element in a byte array of packed elements.", {
                     "name": _str("Name of the field"),
                     "offset": _int("Byte offset from start of data buffer"),
                     "type": numeric})
    grid = _obj("foxglove.Grid", "A 2D grid of data", {
        "timestamp": _time("Timestamp of grid"),
        "frame_id": _str("Frame of reference"),
        "pose": _pose("Origin of grid's corner relative to frame of reference; grid is "
                      "positioned in the x-y plane relative to this origin"),
        "column_count": _int("Number of grid columns"),
        "cell_size": _vector2("Size of single grid cell along x and y axes, relative to `pose`"),
        "row_stride": _int("Number of bytes between rows in `data`"),
        "cell_stride": _int("Number of bytes between cells within a row in `data`"),
        "fields": _array(field, "Fields in `data`. `red`, `green`, `blue`, and `alpha` are "
                                "optional for customizing the grid's color."),
        "data": _bytes("Grid cell data, interpreted using `fields`, in row-major (y-major) "
                       "order")})
    deletion = _obj("foxglove.SceneEntityDeletion",
                    "Command to remove previously published entities", {
                        "timestamp": _time("Timestamp of the deletion. Only matching entities "
                                           "earlier than this timestamp will be deleted."),
                        "type": _enum("foxglove.SceneEntityDeletionType",
                                      "Type of deletion action to perform", [
                                          ("MATCHING_ID", 0, "Delete the existing entity on the "
                                           "same topic that has the provided `id`"),
                                          ("ALL", 1, "Delete all existing entities on the same "
                                           "topic")]),
                        "id": _str("Identifier which must match if `type` is `MATCHING_ID`.")})
    scene_update = _obj("foxglove.SceneUpdate", "An update to the entities displayed in a 3D "
                        "scene", {
                            "deletions": _array(deletion, "Scene entities to delete"),
                            "entities": _array(_scene_entity(), "Scene entities to add or "
                                               "replace")})
    compressed_image = _obj("foxglove.CompressedImage", "A compressed image", {
        "timestamp": _time("Timestamp of image"),
        "frame_id": _str("Frame of reference for the image. The origin of the frame is the "
                         "optical center of the camera. +x points to the right in the image, "
                         "+y points down, and +z points into the plane of the image."),
        "data": _bytes("Compressed image data"),
        "format": _str("Image format. Supported values: `jpeg`, `png`, `webp`, `avif`")})
    return {s["title"]: s for s in (frame_transform, pose_in_frame, poses_in_frame, grid,
                                     scene_update, compressed_image)}


def _camp_schemas() -> dict[str, dict]:
    radio = _obj("camp_mujoco.RadioMeasurement",
                 "The radio link measured at the robot at the end of a decision (or at the "
                 "start), as CampNav's info reports it", {
                     "timestamp": _time("Simulated time of the measurement"),
                     "decision": _int("Decisions completed (0 at the start)"),
                     "cell_names": _array({"type": "string"}, "Cells, in the order of "
                                          "`rsrp_dbm`"),
                     "rsrp_dbm": _array({"type": "number"}, "RSRP of every cell at the robot "
                                        "[dBm]"),
                     "serving_cell": _int("Index of the serving cell (A3-tracked)"),
                     "serving_cell_name": _str("Name of the serving cell"),
                     "serving_rsrp_dbm": _num("RSRP of the serving cell [dBm]"),
                     "sinr_db": _num("SINR of the serving link [dB]"),
                     "throughput_mbps": _num("Shannon rate of the serving link [Mbit/s]"),
                     "handover": _bool("At least one handover during the decision"),
                     "handovers": _int("Handovers during the decision"),
                     "handover_count": _int("Handovers so far in the episode")})
    handover = _obj("camp_mujoco.HandoverEvent",
                    "Serving-cell change(s) decided by the A3 rule during a decision; logged at "
                    "the decision's end", {
                        "timestamp": _time("Simulated time at the end of the decision"),
                        "decision": _int("Decision index (1-based)"),
                        "from_cell": _str("Serving cell before the decision"),
                        "to_cell": _str("Serving cell after the decision"),
                        "handovers": _int("Handovers during the decision"),
                        "handover_count": _int("Handovers so far in the episode")})
    xyyaw = _obj(None, "Planar pose", {"x": _num("[m]"), "y": _num("[m]"),
                                       "yaw": _num("[rad], counter-clockwise from east")})
    decision = _obj("camp_mujoco.Decision",
                    "One planner decision, logged at its start; the outcome fields are what the "
                    "env reported at its end", {
                        "timestamp": _time("Simulated time at the start of the decision"),
                        "index": _int("Decision index (1-based)"),
                        "policy": _str("What decided: astar, oracle or checkpoint:<path>"),
                        "action": _int("Heading index 0..7 (a * 45 deg counter-clockwise from "
                                       "east)"),
                        "heading_deg": _num("Commanded heading [deg]"),
                        "pose_before": xyyaw, "pose_after": xyyaw,
                        "duration_s": _num("Simulated duration of the decision [s]"),
                        "reward": _num("Weighted reward of the decision"),
                        "reward_delay": _num("Unweighted delay term"),
                        "reward_signal": _num("Unweighted signal term"),
                        "reward_handover": _num("Unweighted handover term"),
                        "return": _num("Sum of rewards so far"),
                        "goal_distance_m": _num("Distance to the goal after the decision [m]"),
                        "collided": _bool("The decision ended in a collision"),
                        "reached_goal": _bool("The decision reached the goal"),
                        "truncated": _bool("The episode was truncated after it")})
    return {s["title"]: s for s in (radio, handover, decision)}


FOXGLOVE_TYPES = _foxglove_schemas()
CAMP_TYPES = _camp_schemas()
#: Every schema by name.
SCHEMAS: dict[str, dict] = {**FOXGLOVE_TYPES, **CAMP_TYPES}


def schema_bytes(name: str) -> bytes:
    """The schema ``name`` as UTF-8 JSON for ``mcap.Writer.register_schema``."""
    return json.dumps({"$schema": "https://json-schema.org/draft/2020-12/schema",
                       **SCHEMAS[name]}, separators=(",", ":")).encode()

"""The log's topics and the JSON Schemas of their messages (Foxglove's well-known
schemas by their exact names, and pmcam's own ``pmcam.Metrics``)."""

TOPICS = {"/joints": "foxglove.JointStates", "/tf": "foxglove.FrameTransform",
          "/tcp": "foxglove.PoseInFrame", "/scene": "foxglove.SceneUpdate",
          "/metrics": "pmcam.Metrics", "/log": "foxglove.Log"}

_TIME = {"type": "object", "properties": {"sec": {"type": "integer"}, "nsec": {"type": "integer"}}}
_VEC3 = {"type": "object", "properties": {k: {"type": "number"} for k in "xyz"}}
_QUAT = {"type": "object", "properties": {k: {"type": "number"} for k in "xyzw"}}
_POSE = {"type": "object", "properties": {"position": _VEC3, "orientation": _QUAT}}
_COLOR = {"type": "object", "properties": {k: {"type": "number"} for k in "rgba"}}
SCHEMAS = {
    "foxglove.JointStates": {"title": "foxglove.JointStates", "type": "object", "properties": {
        "timestamp": _TIME, "joints": {"type": "array", "items": {"type": "object", "properties": {
            "name": {"type": "string"}, "position": {"type": "number"}, "velocity": {"type": "number"},
            "acceleration": {"type": "number"}, "effort": {"type": "number"}}}}}},
    "foxglove.FrameTransform": {"title": "foxglove.FrameTransform", "type": "object", "properties": {
        "timestamp": _TIME, "parent_frame_id": {"type": "string"}, "child_frame_id": {"type": "string"},
        "translation": _VEC3, "rotation": _QUAT}},
    "foxglove.PoseInFrame": {"title": "foxglove.PoseInFrame", "type": "object", "properties": {
        "timestamp": _TIME, "frame_id": {"type": "string"}, "pose": _POSE}},
    "foxglove.SceneUpdate": {"title": "foxglove.SceneUpdate", "type": "object", "properties": {
        "deletions": {"type": "array"}, "entities": {"type": "array", "items": {"type": "object", "properties": {
            "timestamp": _TIME, "frame_id": {"type": "string"}, "id": {"type": "string"},
            "lifetime": _TIME, "frame_locked": {"type": "boolean"},
            "lines": {"type": "array", "items": {"type": "object", "properties": {
                "type": {"type": "integer"}, "pose": _POSE, "thickness": {"type": "number"},
                "scale_invariant": {"type": "boolean"}, "points": {"type": "array", "items": _VEC3},
                "color": _COLOR}}}}}}}},
    "foxglove.Log": {"title": "foxglove.Log", "type": "object", "properties": {
        "timestamp": _TIME, "level": {"type": "integer"}, "message": {"type": "string"},
        "name": {"type": "string"}, "file": {"type": "string"}, "line": {"type": "integer"}}},
    "pmcam.Metrics": {"title": "pmcam.Metrics", "type": "object", "properties": {
        "timestamp": _TIME, "s": {"type": "number"}, "row": {"type": "integer"},
        "kappa_v": {"type": "number"}, "kappa_w": {"type": "number"}, "sigma_min_ja": {"type": "number"},
        "alpha_deg": {"type": "number"}, "torsion_deg": {"type": "number"}, "feed": {"type": "number"},
        "tcp_speed": {"type": "number"}, "cutting": {"type": "boolean"}}},
}

LOG_INFO, LOG_WARNING = 2, 3      # foxglove.Log levels

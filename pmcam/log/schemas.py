"""The log's topics and the JSON Schemas of their messages: Foxglove's well-known schemas
as Foxglove publishes them (``foxglove/``, from the npm package ``@foxglove/schemas``), and
pmcam's own ``pmcam.Metrics``."""

import json
from importlib import resources

TOPICS = {"/joints": "foxglove.JointStates", "/tf": "foxglove.FrameTransform",
          "/tcp": "foxglove.PoseInFrame", "/scene": "foxglove.SceneUpdate",
          "/metrics": "pmcam.Metrics", "/log": "foxglove.Log"}

_TIME = {"type": "object", "properties": {"sec": {"type": "integer", "minimum": 0},
                                          "nsec": {"type": "integer", "minimum": 0, "maximum": 999_999_999}},
         "required": ["sec", "nsec"]}
_PER_ACTUATOR = {"type": "array", "items": {"type": "number"}, "minItems": 7, "maxItems": 7}
_NUMBERS = ("s", "kappa_v", "kappa_w", "sigma_min_ja", "alpha_deg", "torsion_deg", "feed", "tcp_speed",
            "kappa_v_min", "kappa_w_min", "sigma_min_ja_min")
_USES = ("stroke_use", "velocity_use", "acceleration_use")
METRICS = {
    "title": "pmcam.Metrics", "type": "object",
    "description": "The plan at one sample: path length done, row, dexterity and its thresholds, centre-limb "
                   "angle, torsion, feed, and each actuator's stroke position and speed and acceleration "
                   "as shares of its limits (L1..L7)",
    "properties": {"timestamp": _TIME, "row": {"type": "integer", "minimum": 0}, "cutting": {"type": "boolean"},
                   **{k: {"type": "number"} for k in _NUMBERS}, **{k: _PER_ACTUATOR for k in _USES},
                   "clearance": {"type": "number", "description": "least clearance between the limbs' bodies "
                                 "(the machine's length unit, as the feed), for a machine with bodies"}},
    "required": ["timestamp", "row", "cutting", *_NUMBERS, *_USES], "additionalProperties": False}


def _published(name: str) -> dict:
    return json.loads(resources.files(__package__).joinpath("foxglove", f"{name}.json").read_text())


SCHEMAS = {**{name: _published(name.removeprefix("foxglove.")) for name in TOPICS.values() if name.startswith("foxglove.")},
           "pmcam.Metrics": METRICS}

LOG_INFO, LOG_WARNING = 2, 3      # foxglove.Log levels

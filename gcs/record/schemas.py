"""JSON Schemas of the decoded channels: ours (gcs.*) and the Foxglove ones its 3D panel reads.

The Foxglove schemas are written by hand, as the subset of the published `foxglove.*` JSON
schemas that we fill (Foxglove picks the panel by schema name; the fields follow
https://docs.foxglove.dev/docs/visualization/message-schemas). This keeps the recorder on its
own writer process and `mcap`, with no second, native MCAP writer (foxglove-sdk) besides it.
"""

from __future__ import annotations

from typing import Any

NUM: dict[str, Any] = {"type": "number"}
VEC3 = {"type": "array", "items": NUM, "minItems": 3, "maxItems": 3}
QUAT = {"type": "array", "items": NUM, "minItems": 4, "maxItems": 4}
MAT3 = {"type": "array", "items": VEC3, "minItems": 3, "maxItems": 3}


def _opt(schema: dict[str, Any]) -> dict[str, Any]:
    """The schema, or null."""
    return {**schema, "type": [schema["type"], "null"]}


def _obj(required: dict[str, Any], optional: dict[str, Any] | None = None) -> dict[str, Any]:
    return {
        "type": "object",
        "properties": {**required, **(optional or {})},
        "required": list(required),
    }


NEIGHBOUR_STATE = _obj(
    {"pos_m": VEC3, "vel_m_s": VEC3, "u_m_s2": VEC3, "stamp_s": NUM, "stale": {"type": "boolean"}}
)

# --- gcs.* --------------------------------------------------------------------------------------
AGENT_CONTROL = _obj(
    {"t_s": NUM, "tau_s": NUM, "pos_m": VEC3, "vel_m_s": VEC3, "u_m_s2": VEC3},
    {
        "saturated": {"type": "boolean"},
        "predicted_pos_m": VEC3, "predicted_vel_m_s": VEC3,  # with the prediction stage: the law's input
        "disturbance_m_s2": VEC3,  # with the disturbance stage: d̂, and u − d̂ was sent
        "guard_m_s2": VEC3,  # with the separation guard: its Δu, and u + Δu was flown
        "sample_age_s": NUM,  # how old the measurement was when the prediction carried it
        "at_tick_pos_m": VEC3, "at_tick_vel_m_s": VEC3,  # the measurement carried to the tick
        "internals": _obj(
            {},
            {
                "ref_pos_m": VEC3, "tracking_error_m": VEC3,  # l0
                "formation_error_m": VEC3, "velocity_error_m_s": VEC3,  # cluster leaders
                "alpha": MAT3, "beta": NUM, "eta_m_s": VEC3, "e_fl_m_s": VEC3,  # followers
                "u_raw_m_s2": VEC3, "saturated": {"type": "boolean"},
            },
        ),
    },
)  # fmt: skip
AGENT_CONTROL["description"] = (
    "One agent's control tick, paper frame: its own kinematics as measured (and, with the "
    "prediction stage, as predicted: the law's input), its (3.1) input u (output, saturated for "
    "followers) and the law's internals."
)
GUARD_PEER = _obj({"pos_m": VEC3, "vel_m_s": VEC3})
BUS_INBOX = _obj(
    {"t_s": NUM, "received": {"type": "object", "additionalProperties": NEIGHBOUR_STATE}},
    {"guard_peers": {"type": "object", "additionalProperties": GUARD_PEER}},
)
BUS_INBOX["description"] = (
    "The neighbour states an agent received over the bus for this tick; guard_peers (an agent "
    "process of its own): the other aircraft's states its separation guard kept clear of."
)
SETPOINT = _obj(
    {
        "t_s": NUM, "q_wxyz": QUAT, "thrust": NUM, "limited": {"type": "boolean"},
        "batch_index": {"type": "integer"}, "batch_size": {"type": "integer"},
    }
)  # fmt: skip
SETPOINT["description"] = (
    "The attitude setpoint sent (q NED→FRD, thrust 0..1); batch_* give its row in the tick's "
    "vectorised attitude mapping."
)
VEHICLE_TELEMETRY = _obj(
    {"t_s": NUM, "phase": {"type": "string"}, "armed": {"type": "boolean"}},
    {
        "time_s": _opt(NUM), "pos_ned_m": _opt(VEC3), "vel_ned_m_s": _opt(VEC3), "q_wxyz": _opt(QUAT),
        "ang_vel_frd_rad_s": _opt(VEC3), "px4_main_mode": {"type": "integer"},
        "px4_sub_mode": {"type": "integer"}, "landed_state": {"type": "integer"},
        "system_status": {"type": "integer"}, "heartbeats": {"type": "integer"},
        "origin_lat_lon_alt": _opt(VEC3), "home_ned_m": _opt(VEC3),
        "prearm_ok": {"type": ["boolean", "null"]}, "preflight_text": {"type": "string"},
        "battery_remaining": {"type": ["number", "null"]}, "estimator_flags": {"type": ["integer", "null"]},
    },
)  # fmt: skip
VEHICLE_TELEMETRY["description"] = (
    "What the state machine knew of one vehicle this period; positions in the mission's common "
    "NED frame (the vehicle's own LOCAL_POSITION_NED placed through its EKF origin)."
)
EVENT = _obj(
    {"t_s": NUM, "kind": {"type": "string"}, "vehicle": {"type": ["string", "null"]}},
    {"detail": {"type": "string"}, "data": {"type": "object"}},
)
COUNT = {"type": "integer", "minimum": 0}
# Per vehicle: MAVLink frames sent and received on its link; of the vehicle's own sequence
# numbers, frames lost, reordered (late) and duplicated; telemetry samples dropped as stale;
# frames the decoder refused (garbage, bad CRCs; recordings before 2026-12-16 have none).
_COUNTED = ("sent", "received", "lost", "reordered", "duplicated", "stale")
MESSAGE_COUNTS = _obj(dict.fromkeys(_COUNTED, COUNT), {"bad": COUNT})
FLIGHT_SUMMARY = _obj(
    {"law": {"type": "string"}},
    {
        "settle_time_s": {"type": "object"},
        "messages": {"type": "object", "additionalProperties": MESSAGE_COUNTS},
    },
)

# --- foxglove.* ---------------------------------------------------------------------------------
TIME = _obj({"sec": {"type": "integer", "minimum": 0}, "nsec": {"type": "integer", "minimum": 0}})
XYZ = _obj({"x": NUM, "y": NUM, "z": NUM})
XYZW = _obj({"x": NUM, "y": NUM, "z": NUM, "w": NUM})
POSE = _obj({"position": XYZ, "orientation": XYZW})
COLOR = _obj({"r": NUM, "g": NUM, "b": NUM, "a": NUM})
_ARRAY: dict[str, Any] = {"type": "array"}

FRAME_TRANSFORMS = _obj(
    {
        "transforms": {
            "type": "array",
            "items": _obj(
                {
                    "timestamp": TIME, "parent_frame_id": {"type": "string"},
                    "child_frame_id": {"type": "string"}, "translation": XYZ, "rotation": XYZW,
                }
            ),
        }
    }
)  # fmt: skip
POSE_IN_FRAME = _obj({"timestamp": TIME, "frame_id": {"type": "string"}, "pose": POSE})
SPHERE = _obj({"pose": POSE, "size": XYZ, "color": COLOR})
LINE = _obj(
    {
        "type": {"type": "integer", "enum": [0, 1, 2]}, "pose": POSE, "thickness": NUM,
        "scale_invariant": {"type": "boolean"}, "points": {"type": "array", "items": XYZ},
        "color": COLOR, "colors": _ARRAY, "indices": _ARRAY,
    }
)  # fmt: skip
TEXT = _obj(
    {
        "pose": POSE, "billboard": {"type": "boolean"}, "font_size": NUM,
        "scale_invariant": {"type": "boolean"}, "color": COLOR, "text": {"type": "string"},
    }
)  # fmt: skip
SCENE_ENTITY = _obj(
    {
        "timestamp": TIME, "frame_id": {"type": "string"}, "id": {"type": "string"}, "lifetime": TIME,
        "frame_locked": {"type": "boolean"}, "metadata": _ARRAY, "arrows": _ARRAY, "cubes": _ARRAY,
        "spheres": {"type": "array", "items": SPHERE}, "cylinders": _ARRAY,
        "lines": {"type": "array", "items": LINE}, "triangles": _ARRAY,
        "texts": {"type": "array", "items": TEXT}, "models": _ARRAY,
    }
)  # fmt: skip
SCENE_UPDATE = _obj({"deletions": _ARRAY, "entities": {"type": "array", "items": SCENE_ENTITY}})

SCHEMAS: dict[str, dict[str, Any]] = {
    "gcs.AgentControl": AGENT_CONTROL,
    "gcs.BusInbox": BUS_INBOX,
    "gcs.AttitudeSetpoint": SETPOINT,
    "gcs.VehicleTelemetry": VEHICLE_TELEMETRY,
    "gcs.Event": EVENT,
    "gcs.FlightSummary": FLIGHT_SUMMARY,
    "foxglove.FrameTransforms": FRAME_TRANSFORMS,
    "foxglove.PoseInFrame": POSE_IN_FRAME,
    "foxglove.SceneUpdate": SCENE_UPDATE,
}

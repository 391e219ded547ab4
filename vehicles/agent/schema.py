"""The agent protocol (docs/protocol.md) in the OpenAPI schema at /api/schema/.

The agents' routes are not REST framework views (the report and the doorbell take a
lean ASGI route, vehicles/agent/route.py), so drf-spectacular cannot see them; this
post-processing hook writes them in by hand, from the same limits the server checks.
"""

from agents.protocol import TASK_STATUSES
from vehicles.agent.validate import (
    EXTRAS_MAX_BYTES,
    EXTRAS_MAX_DEPTH,
    MAX_SET_ASIDE,
    MESSAGE_MAX_CHARS,
    NUMBER_RANGES,
)

BIGINT_MAX = 2**63 - 1
SECURITY: list[dict[str, list[str]]] = [{"agentKey": []}]
TAGS = ["agent"]


def _number(name: str, description: str) -> dict:
    low, high = NUMBER_RANGES[name]
    return {
        "type": "number",
        "nullable": True,
        "minimum": low,
        "maximum": high,
        "description": description,
    }


def _error(description: str) -> dict:
    return {
        "description": description,
        "content": {"application/json": {"schema": {"$ref": "#/components/schemas/AgentError"}}},
    }


def _ok(component: str, description: str) -> dict:
    return {
        "description": description,
        "content": {"application/json": {"schema": {"$ref": f"#/components/schemas/{component}"}}},
    }


ENDPOINT = {
    "type": "object",
    "required": ["host", "port"],
    "properties": {
        "host": {"type": "string", "pattern": r"^[A-Za-z0-9._:%-]{1,100}$"},
        "port": {"type": "integer", "minimum": 1, "maximum": 65535},
    },
}

COMPONENTS = {
    "AgentSample": {
        "type": "object",
        "required": ["seq", "t"],
        "properties": {
            "seq": {"type": "integer", "minimum": 0, "maximum": BIGINT_MAX},
            "t": {"type": "string", "format": "date-time", "maxLength": 40},
            "lat": _number("lat", "WGS84 degrees; with lon, or both null"),
            "lon": _number("lon", "WGS84 degrees"),
            "heading": _number("heading", "compass degrees, 0 = north, clockwise"),
            "speed": _number("speed", "m/s"),
            "battery": _number("battery", "percent"),
            "state": {"type": "string", "maxLength": 32},
            "extras": {
                "type": "object",
                "nullable": True,
                "additionalProperties": True,
                "description": f"at most {EXTRAS_MAX_BYTES} bytes of JSON, nested at most "
                f"{EXTRAS_MAX_DEPTH} deep, finite numbers, no NUL",
            },
        },
    },
    "AgentTaskStatus": {
        "type": "object",
        "required": ["task_id", "revision", "status"],
        "properties": {
            "task_id": {"type": "integer", "minimum": 0, "maximum": BIGINT_MAX},
            "revision": {"type": "integer", "minimum": 0, "maximum": BIGINT_MAX},
            "status": {"type": "string", "enum": list(TASK_STATUSES)},
            "progress": {"type": "number", "minimum": 0, "maximum": 1},
            "message": {"type": "string", "description": f"kept to {MESSAGE_MAX_CHARS} chars"},
        },
    },
    "AgentEndpoint": ENDPOINT,
    "AgentSetAside": {
        "type": "object",
        "required": ["boot_id", "reason"],
        "properties": {
            "boot_id": {"type": "string", "pattern": r"^[A-Za-z0-9_-]{8,64}$"},
            "seq": {"type": "integer", "nullable": True, "minimum": 0, "maximum": BIGINT_MAX},
            "reason": {"type": "string"},
        },
    },
    "AgentReport": {
        "type": "object",
        "required": ["boot_id"],
        "properties": {
            "boot_id": {"type": "string", "pattern": r"^[A-Za-z0-9_-]{8,64}$"},
            "samples": {
                "type": "array",
                "maxItems": 500,
                "items": {"$ref": "#/components/schemas/AgentSample"},
            },
            "task_status": {
                "type": "array",
                "items": {"$ref": "#/components/schemas/AgentTaskStatus"},
            },
            "m2m": {"allOf": [{"$ref": "#/components/schemas/AgentEndpoint"}], "nullable": True},
            "set_aside": {
                "type": "array",
                "maxItems": MAX_SET_ASIDE,
                "items": {"$ref": "#/components/schemas/AgentSetAside"},
                "description": "samples the agent set aside since its last answered report",
            },
        },
    },
    "AgentDirective": {
        "type": "object",
        "nullable": True,
        "required": ["task_id", "revision", "kind", "params"],
        "properties": {
            "task_id": {"type": "integer"},
            "revision": {"type": "integer"},
            "kind": {"type": "string"},
            "params": {"type": "object", "additionalProperties": True},
            "expires_at": {"type": "string", "format": "date-time", "nullable": True},
        },
    },
    "AgentAnswer": {
        "type": "object",
        "required": ["acked_seq", "directive", "stop", "server_time", "config"],
        "properties": {
            "acked_seq": {"type": "integer", "nullable": True},
            "directive": {"$ref": "#/components/schemas/AgentDirective"},
            "stop": {"type": "boolean"},
            "server_time": {"type": "string", "format": "date-time"},
            "config": {"type": "object", "additionalProperties": True},
        },
    },
    "AgentProblem": {
        "type": "object",
        "required": ["field", "message"],
        "properties": {
            "sample": {"type": "integer", "nullable": True},
            "field": {"type": "string"},
            "message": {"type": "string"},
        },
    },
    "AgentError": {
        "type": "object",
        "required": ["error"],
        "properties": {
            "error": {"type": "string"},
            "problems": {"type": "array", "items": {"$ref": "#/components/schemas/AgentProblem"}},
        },
    },
    "AgentWait": {
        "type": "object",
        "required": ["revision"],
        "properties": {"revision": {"type": "integer", "nullable": True, "minimum": 0}},
    },
    "AgentWaitAnswer": {
        "type": "object",
        "required": ["revision", "server_time"],
        "properties": {
            "revision": {"type": "integer"},
            "server_time": {"type": "string", "format": "date-time"},
        },
    },
}

REFUSED = {
    "401": _error("a missing, unknown or revoked key"),
    "415": _error("the body is not JSON (Content-Type: application/json)"),
    "503": _error("the server could not store or wait just now; send it again"),
}

PATHS = {
    "/api/agent/v1/report": {
        "post": {
            "operationId": "agent_report",
            "summary": "Report samples and task statuses; the answer carries the directive",
            "tags": TAGS,
            "security": SECURITY,
            "requestBody": {
                "required": True,
                "content": {
                    "application/json": {"schema": {"$ref": "#/components/schemas/AgentReport"}}
                },
            },
            "responses": {
                "200": _ok("AgentAnswer", "stored; the vehicle's directive and Stop flag"),
                "400": _error("invalid: each problem names the sample and field"),
                "413": _error("the body is too large"),
                **REFUSED,
            },
        }
    },
    "/api/agent/v1/wait": {
        "post": {
            "operationId": "agent_wait",
            "summary": "The doorbell: answers when the vehicle's command revision changes",
            "tags": TAGS,
            "security": SECURITY,
            "requestBody": {
                "required": True,
                "content": {
                    "application/json": {"schema": {"$ref": "#/components/schemas/AgentWait"}}
                },
            },
            "responses": {
                "200": _ok("AgentWaitAnswer", "the revision, changed or after 20 s"),
                "400": _error("invalid: the problem names the field"),
                "413": _error("a body over 1 KiB"),
                **REFUSED,
            },
        }
    },
    "/api/agent/v1/camera": {
        "post": {
            "operationId": "agent_camera",
            "summary": "The latest roof-camera frame (a whole JPEG, at most 4096 px a side)",
            "tags": TAGS,
            "security": SECURITY,
            "requestBody": {
                "required": True,
                "content": {"image/jpeg": {"schema": {"type": "string", "format": "binary"}}},
            },
            "responses": {
                "204": {"description": "kept"},
                "400": _error("not a whole JPEG, or too many pixels"),
                "401": REFUSED["401"],
                "413": _error("larger than the camera limit (2 MB)"),
                "415": _error("the body is not image/jpeg"),
            },
        }
    },
}


def add_agent_api(result: dict, generator, request, public) -> dict:
    """drf-spectacular POSTPROCESSING_HOOKS: the agent protocol's paths and components."""
    result.setdefault("paths", {}).update(PATHS)
    components = result.setdefault("components", {})
    components.setdefault("schemas", {}).update(COMPONENTS)
    components.setdefault("securitySchemes", {})["agentKey"] = {
        "type": "http",
        "scheme": "bearer",
        "description": "the vehicle's own key (python manage.py vehicle_key ...)",
    }
    return result

"""JSON Schema of ``plan-bench --json`` output (REFERENCE section 9), for validators and tests."""

RESULT_SCHEMA = {
    "type": "object",
    "required": ["config", "results"],
    "properties": {
        "config": {
            "type": "object",
            "required": ["episodes", "seed", "budget", "horizon_steps"],
            "properties": {"episodes": {"type": "integer", "minimum": 1}, "seed": {"type": "integer"},
                           "budget": {"type": "integer", "minimum": 1}, "horizon_steps": {"type": "integer"}},
        },
        "results": {
            "type": "array",
            "minItems": 1,
            "items": {
                "type": "object",
                "required": ["name", "kind", "n_primitives", "episodes", "successes", "success_rate",
                             "avg_samples", "us_per_sample", "wall_s"],
                "properties": {
                    "name": {"type": "string"},
                    "kind": {"enum": ["skills", "min-dispersion"]},
                    "n_primitives": {"type": "integer", "minimum": 1},
                    "episodes": {"type": "integer", "minimum": 1},
                    "successes": {"type": "integer", "minimum": 0},
                    "success_rate": {"type": "number", "minimum": 0, "maximum": 1},
                    "avg_samples": {"type": ["number", "null"], "minimum": 0},
                    "us_per_sample": {"type": "number", "minimum": 0},
                    "wall_s": {"type": "number", "minimum": 0},
                    "by_lane_distance": {  # ours, not REFERENCE's: the outcome per |goal lane - start lane|
                        "type": "object",
                        "propertyNames": {"pattern": "^[1-9][0-9]*$"},
                        "additionalProperties": {
                            "type": "object",
                            "required": ["episodes", "successes", "success_rate", "avg_samples"],
                            "properties": {
                                "episodes": {"type": "integer", "minimum": 1},
                                "successes": {"type": "integer", "minimum": 0},
                                "success_rate": {"type": "number", "minimum": 0, "maximum": 1},
                                "avg_samples": {"type": ["number", "null"], "minimum": 0},
                            },
                        },
                    },
                },
            },
        },
    },
}

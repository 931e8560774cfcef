"""JSON Schema of ``plan-bench --json`` output (REFERENCE section 9), for validators and tests."""

_INTERVAL = {"type": "array", "items": {"type": "number"}, "minItems": 2, "maxItems": 2}

# Ours, not REFERENCE's: one paired comparison of two sets on the same episodes.
_COMPARISON = {
    "type": "object",
    "required": ["a", "b", "episodes", "only_a_solved", "only_b_solved", "success_p", "both_solved",
                 "mean_samples_a", "mean_samples_b", "mean_difference", "difference_ci95", "a_fewer", "b_fewer"],
    "properties": {
        "a": {"type": "string"},
        "b": {"type": "string"},
        "episodes": {"type": "integer", "minimum": 1},
        "only_a_solved": {"type": "integer", "minimum": 0},
        "only_b_solved": {"type": "integer", "minimum": 0},
        "success_p": {"type": "number", "minimum": 0, "maximum": 1},
        "both_solved": {"type": "integer", "minimum": 0},
        "mean_samples_a": {"type": ["number", "null"], "minimum": 0},
        "mean_samples_b": {"type": ["number", "null"], "minimum": 0},
        "mean_difference": {"type": ["number", "null"]},
        "difference_ci95": {"oneOf": [{"type": "null"}, _INTERVAL]},
        "a_fewer": {"type": "integer", "minimum": 0},
        "b_fewer": {"type": "integer", "minimum": 0},
    },
}

RESULT_SCHEMA = {
    "type": "object",
    "required": ["config", "results"],
    "properties": {
        "config": {
            "type": "object",
            "required": ["episodes", "seed", "budget", "horizon_steps"],
            "properties": {"episodes": {"type": "integer", "minimum": 1}, "seed": {"type": "integer"},
                           "budget": {"type": "integer", "minimum": 1}, "horizon_steps": {"type": "integer"},
                           # ours: the search variant (planner.search.PlanConfig)
                           "epsilon": {"type": "number", "minimum": 0, "maximum": 1},
                           "expand": {"enum": ["all", "one"]},
                           "lattice": {"oneOf": [{"type": "null"}, {"type": "array", "minItems": 4, "maxItems": 4,
                                                                    "items": {"type": "number", "exclusiveMinimum": 0}}]}},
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
                    # custom: a PrimitiveSet given as it is
                    "kind": {"enum": ["skills", "min-dispersion", "lane-change", "custom"]},
                    "n_primitives": {"type": "integer", "minimum": 1},
                    "episodes": {"type": "integer", "minimum": 1},
                    "successes": {"type": "integer", "minimum": 0},
                    "success_rate": {"type": "number", "minimum": 0, "maximum": 1},
                    "avg_samples": {"type": ["number", "null"], "minimum": 0},
                    "us_per_sample": {"type": "number", "minimum": 0},
                    "wall_s": {"type": "number", "minimum": 0},  # the set's whole run, start-up and warm-up included
                    "mirrored": {"type": "boolean"},  # ours: the skills plus their mirror images
                    "samples_ci95": {"oneOf": [{"type": "null"}, _INTERVAL]},  # ours: avg_samples' 95 % interval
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
        "comparisons": {"type": "array", "items": _COMPARISON},
    },
}

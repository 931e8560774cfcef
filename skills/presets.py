"""Named training runs reproducing the paper's skill repertoires (Figures 1-8).

A preset is an environment (Gymnasium id and settings), a DIAYN and a SAC
configuration and a training length in environment steps. ``get_preset(name)``
returns one; ``PRESETS`` lists them all.

Measured convergence (seed 0, 1 thread on a shared 2-core machine): on
``highway_prior`` the episode return plateaus (~75-80) by about 100k steps and
the discriminator accuracy reaches 0.58 at 65k, 0.73 at 150k; the Figure 7
behaviour (straight in-lane skills plus some one- and two-lane changes) is
already visible at 70k. ``gridworld_diagonal`` reaches accuracy 0.81 at 16k and
0.93 at 40k, with the skills fanned out toward the corners. Highway presets
keep the authors' 150k steps (150 x 1000) with 250 updates per 1000 steps, so
one runs in ~12 minutes on one contended core; gridworld presets use 40k.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields, is_dataclass, replace

from planner.fields import check_fields, coerce_text, field_type
from skills.diayn import DIAYNConfig
from skills.envs import (
    ENV_IDS, BatchVectorEnv, check_env_kwargs, check_settings_take_effect, env_config_type, plain_env_kwargs,
)
from skills.sac import SACConfig

GRIDWORLD, HIGHWAY, TRAFFIC = "skillplan/Gridworld-v0", "skillplan/Highway-v0", "skillplan/HighwayTraffic-v0"


@dataclass(frozen=True)
class Preset:
    """One training run: where, what, how long."""

    name: str
    env_id: str
    diayn: DIAYNConfig
    sac: SACConfig
    steps: int  #: training length, environment steps
    env_kwargs: dict = field(default_factory=dict)  #: settings passed to the env factory
    note: str = ""  #: what the run reproduces and how its length was chosen

    def __post_init__(self) -> None:
        check_fields(self)
        if not self.name.strip():  # it names the skill file's rows in benchmark tables and plots
            raise ValueError(f"name must be a non-empty string, got {self.name!r}")
        if self.env_id not in ENV_IDS:
            raise ValueError(f"env_id must be one of {', '.join(ENV_IDS)}, got {self.env_id!r}")
        if self.steps < 1:
            raise ValueError(f"steps must be >= 1, got {self.steps}")
        object.__setattr__(self, "env_kwargs", plain_env_kwargs(self.env_id, self.env_kwargs))
        check_settings_take_effect(self.env_id, self.env_kwargs)  # refused now, not when training starts

    def settings(self) -> dict:
        """What a run of this preset trains with, as plain values: the environment, its settings and
        the DIAYN and SAC configs (a resumed run must match its checkpoint's)."""
        return {"env_id": self.env_id, "env_kwargs": self.env_kwargs, "diayn": self.diayn.to_dict(),
                "sac": self.sac.to_dict()}

    def with_overrides(self, overrides: list[str]) -> "Preset":
        """This preset with ``SECTION.FIELD=VALUE`` overrides applied (sections: diayn, sac, env).

        ``VALUE`` is read for the field's type (``planner.fields.coerce_text``): ``false`` is False
        for a bool, ``1e4`` is 10000 for an int, a Python literal where it is one (``0.02``,
        ``(256, 256)``) and a string otherwise (``env.start_lane=random``). The result is named
        after its overrides, e.g. ``highway_prior+diayn.beta=0.02``, with the values as the config
        holds them and the fields in sorted order, so that equal settings written differently
        (``[256,256]``, ``(256, 256)``; ``1`` and ``1.0`` for a float; in another order; a field
        given twice, where the last value counts) give the same name, and so the same default run
        folder; a resumed run must repeat them (resuming compares ``settings()``, not names).
        """
        preset, named = self._applied(overrides)
        return replace(preset, name=self.name + "".join(f"+{key}={text}" for key, text in sorted(dict(named).items())))

    def former_names(self, overrides: list[str]) -> list[str]:
        """What earlier versions named this preset with ``overrides``, so that ``--resume`` still finds
        such a run's folder: the overrides as written, then their values as the config holds them, both
        in the order given (names are sorted now)."""
        as_written = self.name + "".join(f"+{item}" for item in overrides)
        as_held = self.name + "".join(f"+{key}={text}" for key, text in self._applied(overrides)[1])
        return list(dict.fromkeys([as_written, as_held]))

    def _applied(self, overrides: list[str]) -> tuple["Preset", list[tuple[str, str]]]:
        """This preset with ``overrides`` applied in order, and each override's field and value as named."""
        preset, named = self, []
        for item in overrides:
            key, sep, text = item.partition("=")
            section, _, attr = key.partition(".")
            if not sep or not attr or section not in ("diayn", "sac", "env"):
                raise ValueError(f"override {item!r} must look like diayn.FIELD=VALUE, sac.FIELD=VALUE or env.FIELD=VALUE")
            try:
                preset, value = preset._override(section, attr, text)
            except TypeError as error:  # a config's range check met a value of another type
                raise ValueError(f"override {item!r}: {error}") from error
            named.append((key, _name_text(value)))
        return preset, named

    def _override(self, section: str, attr: str, text: str) -> tuple["Preset", object]:
        """This preset with field ``attr`` of ``section`` set from its command-line text, and the
        value as the config holds it (checked and made plain)."""
        config_type = env_config_type(self.env_id) if section == "env" else type(getattr(self, section))
        if attr not in {f.name for f in fields(config_type)}:
            raise ValueError(f"{self.env_id} has no setting {attr!r}" if section == "env"
                             else f"{config_type.__name__} has no field {attr!r}")
        annotation = field_type(config_type, attr)
        if is_dataclass(annotation):
            raise ValueError(f"{config_type.__name__}.{attr} is a nested config; it cannot be set from text")
        value = coerce_text(text, annotation)
        if section == "env":
            env_kwargs = {**self.env_kwargs, attr: value}
            check_env_kwargs(self.env_id, env_kwargs)
            preset = replace(self, env_kwargs=env_kwargs)
            return preset, preset.env_kwargs[attr]
        config = replace(getattr(self, section), **{attr: value})
        return replace(self, **{section: config}), getattr(config, attr)

    def make_env(self, num_envs: int | None = None) -> BatchVectorEnv:
        """The preset's vector environment (``num_envs`` defaults to the DIAYN config's)."""
        return ENV_IDS[self.env_id][1](self.diayn.num_envs if num_envs is None else num_envs, **self.env_kwargs)


def _name_text(value: object) -> str:
    """An override's value in a run's name: a string as it is, anything else as the Python literal
    ``--set`` reads back, without spaces (``(256,256)``), as the name also names the run's folder."""
    return value if isinstance(value, str) else repr(value).replace(" ", "")


_GRID_SAC = SACConfig(gamma=0.95)
_DRIVE_SAC = SACConfig(gamma=0.99)
_GRID_DIAYN = DIAYNConfig(features="all", num_envs=10, steps_per_iteration=400, updates_per_iteration=200)
# Highway episodes last about 48 steps; 10 envs x 100 steps per iteration.
_DRIVE_DIAYN = DIAYNConfig(num_envs=10, steps_per_iteration=1000, updates_per_iteration=250)
# The paper's DIAYN + prior (Figures 7-8, Table 1): lane-keeping prior, discriminator on speed + lane.
_PRIOR_DIAYN = replace(_DRIVE_DIAYN, features="speed,lane", prior="lane_keeping")


def _presets() -> dict[str, Preset]:
    grid = [
        Preset("gridworld", GRIDWORLD, _GRID_DIAYN, _GRID_SAC, 40_000,
               note="Figure 1: DIAYN, each skill goes to a point and stays."),
        Preset("gridworld_diagonal", GRIDWORLD, replace(_GRID_DIAYN, prior="diagonal"), _GRID_SAC, 40_000,
               note="Figure 2: diagonal prior, skills head for the four corners at different angles "
                    "(accuracy 0.93 at 40k steps)."),
        Preset("gridworld_diagonal_strong", GRIDWORLD, replace(_GRID_DIAYN, prior="diagonal", beta=0.5), _GRID_SAC,
               40_000, note="gridworld_diagonal with the prior weighted 0.5 instead of 0.05: every skill ends in a "
                            "corner, as Figure 2 shows (docs/experiments.md)."),
        Preset("gridworld_row", GRIDWORLD, replace(_GRID_DIAYN, prior="row"), _GRID_SAC, 40_000,
               note="Figure 3: row prior, skills stay within y in [-3, 3]."),
    ]
    drive = [
        Preset("highway_full", HIGHWAY, replace(_DRIVE_DIAYN, features="all"), _DRIVE_SAC, 150_000,
               note="Figure 4: DIAYN on the full observation."),
        Preset("highway_lines", HIGHWAY, replace(_DRIVE_DIAYN, features="speed,lane,dist_left_line,dist_right_line"),
               _DRIVE_SAC, 150_000, note="Figure 5: speed + lane + lane lines; many skills leave their lane."),
        Preset("highway_speed_lane", HIGHWAY, replace(_DRIVE_DIAYN, features="speed,lane"), _DRIVE_SAC, 150_000,
               note="Figure 6: speed + lane; Table 1's DIAYN skill set, shipped as diayn.pt."),
        Preset("highway_prior", HIGHWAY, _PRIOR_DIAYN, _DRIVE_SAC, 150_000,
               note="Figure 7: lane-keeping prior on speed + lane; Table 1's DIAYN + prior skill set "
                    "shipped as diayn_prior.pt (behaviour visible at 70k, return plateau ~100k)."),
        Preset("highway_prior_warmup", HIGHWAY, replace(_PRIOR_DIAYN, beta_warmup_steps=100_000), _DRIVE_SAC, 150_000,
               note="highway_prior with the prior's weight ramped up from 0 over the first 100k steps; "
                    "shipped as diayn_prior_warmup.pt, planned with its mirror images beside Table 1 "
                    "(docs/experiments.md)."),
        Preset("highway_prior_tied", HIGHWAY, replace(_PRIOR_DIAYN, beta_warmup_steps=150_000, mirror_skills=True),
               _DRIVE_SAC, 150_000, env_kwargs={"start_lane": "random"},
               note="highway_prior with the prior's weight ramped up over the whole run, skills 5-9 tied to "
                    "the mirror images of skills 0-4 and random start lanes; shipped as diayn_prior_tied.pt, "
                    "the 10-skill prior set beside Table 1 (docs/experiments.md)."),
        # Ablation, not shipped: highway_speed_lane and highway_prior with every episode starting in a random
        # lane (the benchmark starts in any lane). Measured on 300 benchmark episodes it did not plan better
        # (docs/experiments.md).
        Preset("highway_speed_lane_random", HIGHWAY, replace(_DRIVE_DIAYN, features="speed,lane"), _DRIVE_SAC,
               150_000, env_kwargs={"start_lane": "random"}, note="highway_speed_lane from a random start lane."),
        Preset("highway_prior_random", HIGHWAY, _PRIOR_DIAYN, _DRIVE_SAC, 150_000, env_kwargs={"start_lane": "random"},
               note="highway_prior from a random start lane."),
        Preset("traffic_prior", TRAFFIC, _PRIOR_DIAYN, _DRIVE_SAC, 150_000,
               note="Figure 8: lane-keeping prior on speed + lane, in traffic."),
    ]
    return {p.name: p for p in grid + drive}


PRESETS: dict[str, Preset] = _presets()


def get_preset(name: str) -> Preset:
    """The preset called ``name``; a ``ValueError`` lists the known names otherwise."""
    if name not in PRESETS:
        raise ValueError(f"unknown preset {name!r}; known: {', '.join(PRESETS)}")
    return PRESETS[name]


def canonical_name(name: str) -> str | None:
    """A run's name as ``with_overrides`` spells it now (fields sorted, values as the config holds them),
    from a name spelt as written on the command line (how runs were named before); None if it does not
    parse. Resuming uses it for runs named the old way."""
    if not isinstance(name, str):
        return None
    base, *overrides = name.split("+")
    try:
        return get_preset(base).with_overrides(overrides).name
    except (ValueError, TypeError):
        return None

"""The speed benchmarks and skillplan-demo refuse bad input in one line, before any long work, and end
quietly when their reader stops reading."""

import os
import subprocess
import sys

import numpy as np
import pytest

from evaluation import bench_env, bench_primitives, bench_sac
from planner import bench as planner_bench
from skills import demo


def usage_error(main, argv, prog, capsys) -> str:
    """The one error line of ``main(argv)``, which must exit with status 2 and name itself ``prog`` however it
    was started (pytest's argv here)."""
    with pytest.raises(SystemExit) as exit_info:
        main(argv)
    err = capsys.readouterr().err
    assert exit_info.value.code == 2 and "Traceback" not in err, err
    errors = [line for line in err.splitlines() if "error:" in line]
    assert len(errors) == 1 and errors[0].startswith(f"{prog}: error: "), err
    return errors[0]


@pytest.mark.parametrize("argv, message", [
    (["--sets", "min-dispersion:10,skills:diyan"], "no skill file 'diyan'"),
    (["--sets", "min-dispersion:7"], "no shipped min-dispersion set with n=7"),
    (["--sets", "lattice:3"], "unknown primitive kind 'lattice'"),
    (["--calls", "0"], "argument --calls: must be an integer >= 1, got '0'"),
])
def test_bench_primitives_refuses_bad_input(argv, message, capsys):
    assert message in usage_error(bench_primitives.main, argv, "skillplan-bench-primitives", capsys)


@pytest.mark.parametrize("argv, message", [
    (["--scenarios", "0"], "argument --scenarios: must be an integer in [1, 100000], got '0'"),
    (["--scenarios", str(10**11)], f"argument --scenarios: must be an integer in [1, 100000], got '{10**11}'"),
    (["--repeats", "-1"], "argument --repeats: must be an integer in [1, 1000], got '-1'"),
    (["--primitives", "10,0"], "argument --primitives: must be an integer in [1, 10000], got '0'"),
    (["--primitives", "ten"], "argument --primitives: must be an integer in [1, 10000], got 'ten'"),
    (["--controls", "/nonexistent/nope.npz"], "cannot read a 'controls' array from '/nonexistent/nope.npz'"),
    (["--seed", "-1"], "seed must be an integer >= 0"),
    (["--budget", "0"], "budget must be an integer >= 1"),
    (["--horizon", "3"], "horizon=3 steps is shorter than one primitive"),
    (["--primitives", ""], "no primitive set to time"),
    (["--primitives", f"10,{10**20}"], f"argument --primitives: must be an integer in [1, 10000], got '{10**20}'"),
])
def test_planner_bench_refuses_bad_input(argv, message, capsys):
    assert message in usage_error(planner_bench.main, argv, "skillplan-planner-bench", capsys)


@pytest.mark.parametrize("main, prog, module, argv", [
    (bench_env.main, "skillplan-bench-env", "highway_env",
     ["--num-envs", "1", "--steps", "1", "--peer-steps", "1", "--repeats", "1"]),
    (bench_sac.main, "skillplan-bench-sac", "stable_baselines3", ["--updates", "1", "--repeats", "1"]),
], ids=["bench_env", "bench_sac"])
def test_benchmarks_without_their_peer_give_the_install_hint(main, prog, module, argv, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, module, None)  # import fails as if the bench extra were not installed
    line = usage_error(main, argv, prog, capsys)
    assert f"needs {module}" in line and "pip install -e '.[bench]'" in line


@pytest.mark.parametrize("main, prog, argv", [
    (bench_env.main, "skillplan-bench-env", ["--repeats", "0"]),
    (bench_env.main, "skillplan-bench-env", ["--steps", "0"]),
    (bench_sac.main, "skillplan-bench-sac", ["--updates", "0"]),
])
def test_benchmarks_refuse_counts_below_one(main, prog, argv, capsys):
    assert f"argument {argv[0]}: must be an integer >= 1" in usage_error(main, argv, prog, capsys)


@pytest.mark.parametrize("num_envs", ["0", "100001", str(10**8)])  # 10**8 was a MemoryError traceback
def test_bench_env_refuses_environment_counts_outside_1_to_100000(num_envs, capsys):
    line = usage_error(bench_env.main, ["--num-envs", num_envs, "--steps", "1", "--repeats", "1"],
                       "skillplan-bench-env", capsys)
    assert f"argument --num-envs: must be an integer in [1, 100000], got '{num_envs}'" in line


@pytest.mark.parametrize("peer", ["CartPole-v1", "skillplan/Highway-v0", "merge-v0"])
def test_bench_env_refuses_a_peer_that_is_not_a_highway_env_highway(peer, capsys):
    """CartPole-v1 was a TypeError traceback (it takes no config), skillplan/Highway-v0 a ValueError one."""
    line = usage_error(bench_env.main, ["--peer", peer], "skillplan-bench-env", capsys)
    assert f"argument --peer: invalid choice: '{peer}'" in line and "highway-fast-v0" in line


class _FakeVectorEnv:
    """Records the actions it is stepped with; raises ``_Stopped`` at step ``stop_after + 1``."""

    def __init__(self, stop_after: int | None = None) -> None:
        self.actions: list = []
        self.stop_after = stop_after

    def reset(self, seed: int) -> None:
        pass

    def step(self, actions) -> None:
        if len(self.actions) == self.stop_after:
            raise _Stopped
        self.actions.append(actions.copy())

    def close(self) -> None:
        pass


class _Stopped(Exception):
    pass


def test_bench_env_draws_its_actions_a_chunk_at_a_time_as_one_stream(monkeypatch):
    """All 10**10 steps' actions were drawn before the first step: numpy's 9.31 TiB ArrayMemoryError traceback."""
    env = _FakeVectorEnv(stop_after=3)
    monkeypatch.setattr(bench_env.gym, "make_vec", lambda env_id, num_envs: env)
    with pytest.raises(_Stopped):
        bench_env.ours_steps_per_second(64, 10**10, seed=0)
    assert len(env.actions) == 3
    env = _FakeVectorEnv()
    monkeypatch.setattr(bench_env.gym, "make_vec", lambda env_id, num_envs: env)
    monkeypatch.setattr(bench_env, "ACTION_CHUNK", 7)  # 2 steps of 3 environments a chunk
    bench_env.ours_steps_per_second(3, 5, seed=4)
    drawn_at_once = np.random.default_rng(4).uniform(-1.0, 1.0, (5, 3, 2)).astype(np.float32)
    np.testing.assert_array_equal(env.actions, drawn_at_once)


def test_bench_sac_refuses_thread_counts_outside_1_to_1024(capsys):
    for threads in ("0", "1025", str(10**20)):  # 100000 crashed torch's thread pool, 10**20 gave an overflow traceback
        line = usage_error(bench_sac.main, ["--threads", threads], "skillplan-bench-sac", capsys)
        assert f"argument --threads: must be an integer in [1, 1024], got '{threads}'" in line


def test_bench_sac_loop_refuses_updates_its_environments_cannot_share_before_any_set_up(capsys, monkeypatch):
    """Was a ValueError traceback from DIAYNConfig, after the bench extra's import."""
    monkeypatch.setitem(sys.modules, "stable_baselines3", None)  # the check comes before the extra is needed
    line = usage_error(bench_sac.main, ["--loop", "--updates", "15", "--repeats", "1"], "skillplan-bench-sac", capsys)
    assert "--loop needs --updates a multiple of 10 (the highway environments stepped together), got 15" in line


def test_demo_refuses_a_negative_seed_by_name(tmp_path, capsys):
    line = usage_error(demo.main, ["--seed", "-1", "--out", str(tmp_path / "d.png")], "skillplan-demo", capsys)
    assert "argument --seed: must be an integer >= 0" in line


@pytest.mark.parametrize("rollouts", ["0", "-1", "1001"])
def test_demo_refuses_rollouts_outside_1_to_1000(rollouts, tmp_path, capsys):
    line = usage_error(demo.main, ["--rollouts", rollouts, "--out", str(tmp_path / "demo.png")], "skillplan-demo",
                       capsys)
    assert "argument --rollouts: must be an integer in [1, 1000]" in line and not list(tmp_path.iterdir())


def test_demo_creates_the_folder_and_names_the_file_it_writes(tmp_path, capsys):
    demo.main(["--rollouts", "1", "--out", str(tmp_path / "new" / "dir" / "demo")])
    written = tmp_path / "new" / "dir" / "demo.png"  # the extension matplotlib would have added silently
    assert written.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert capsys.readouterr().out.strip() == f"wrote {written}"


def test_demo_refuses_an_unwritable_output_in_one_line(tmp_path, capsys):
    (tmp_path / "file").write_text("")  # a file where the output's folder goes
    line = usage_error(demo.main, ["--rollouts", "1", "--out", str(tmp_path / "file" / "demo.png")],
                       "skillplan-demo", capsys)
    assert "is a file, not a folder" in line


@pytest.mark.parametrize("unbuffered", ["1", ""])
@pytest.mark.parametrize("argv", [
    ["planner.bench", "--scenarios", "1", "--repeats", "1", "--primitives", "10,20"],
    ["evaluation.bench_primitives", "--sets", "min-dispersion:10,min-dispersion:50", "--calls", "1", "--repeats", "1"],
], ids=["planner_bench", "bench_primitives"])
def test_benchmarks_to_a_reader_that_stops_reading_end_quietly(argv, unbuffered):
    """``skillplan-planner-bench | head`` ended in a BrokenPipeError traceback: the benchmarks print as they go."""
    proc = subprocess.Popen([sys.executable, "-m", *argv], env={**os.environ, "PYTHONUNBUFFERED": unbuffered},
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    proc.stdout.close()  # the reader is gone before the first line (the imports alone take longer)
    err = proc.communicate(timeout=300)[1].decode()
    assert proc.returncode == 0 and "Traceback" not in err, err


def test_a_command_writing_to_a_socket_whose_reader_has_gone_ends_quietly():
    """A socket (journald's stdout, say) shows a gone reader as a hang-up, as pipes do on macOS, not as an error."""
    import socket

    ours, theirs = socket.socketpair()
    theirs.close()  # the reader is gone before the first line
    proc = subprocess.Popen([sys.executable, "-m", "baselines.mindisp", "show", "100"], stdout=ours,
                            stderr=subprocess.PIPE)
    ours.close()
    err = proc.communicate(timeout=120)[1].decode()
    assert proc.returncode == 0 and "Traceback" not in err, err

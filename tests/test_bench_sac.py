"""bench_sac's parallel-learner variant: its timing is only meaningful if it does the updates it is timed for."""

import torch

from evaluation import bench_sac


def test_parallel_learners_share_the_updates_on_one_thread_each_and_restore_the_thread_count(monkeypatch):
    calls = []

    class Learner:
        def update(self, n: int) -> None:
            calls.append((n, torch.get_num_threads()))

    monkeypatch.setattr(bench_sac, "make_ours", lambda seed, fused_adam: Learner())
    threads = torch.get_num_threads()
    torch.set_num_threads(2)
    try:
        bench_sac.parallel_learners(3)(7)
        assert torch.get_num_threads() == 2  # the variants timed after it keep their threads
    finally:
        torch.set_num_threads(threads)
    assert sorted(n for n, _ in calls) == [2, 2, 3]
    assert {t for _, t in calls} == {1}

"""render/stats.py: stage seconds, and compile seconds kept apart from them."""
import time

from rtpy.render.stats import RenderStats


def test_a_stage_counts_its_time_but_not_the_compiling_within_it():
    compiled = [0.0]
    stats = RenderStats(compile_clock=lambda: compiled[0])
    start = time.perf_counter()
    with stats.stage("intersect_closest"):
        time.sleep(0.05)
        compiled[0] += 0.04  # of those 0.05 s, 0.04 were a compilation
    with stats.stage("intersect_closest"):
        time.sleep(0.02)
    elapsed = time.perf_counter() - start
    assert stats.compile_seconds == 0.04
    assert elapsed - 0.04 - 0.005 < stats.stage_seconds["intersect_closest"] <= elapsed - 0.04
    assert "compiling kernels:" in stats.report()


def test_without_compiling_the_report_says_nothing_of_it():
    stats = RenderStats()
    with stats.stage("shade_direct"):
        pass
    assert stats.compile_seconds == 0.0 and "compiling" not in stats.report()

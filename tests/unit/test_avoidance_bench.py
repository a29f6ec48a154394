"""The benchmark module runs and reports every figure (no timing is asserted here)."""

import json

from core.avoidance import bench


def test_bench_quick_json_and_text(capsys):
    assert bench.main(["--quick", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    for key in ("vfh_20x20", "vfh_200x200", "vfh_20x20_empty_window", "astar_200x200_maze",
                "distance_cached"):
        assert report["results"][key]["best_us"] > 0
    assert report["results"]["astar_200x200_maze"]["found"]
    assert set(report["targets_met"]) == {"vfh_20x20", "vfh_200x200"}
    bench._print(report)
    out = capsys.readouterr().out
    assert "vfh_20x20" in out and "target vfh_200x200" in out

"""``hrc play``'s page during a trial (issue 29): frames per second, input latency, websocket traffic and the
loop's late ticks, one short trial per condition played by a script in headless Chromium (software WebGL),
measured by :func:`hrc.book.probe.measure` (``make bench``; the machine's load is in each row)."""
from __future__ import annotations

import pytest

from hrc.book import browser, probe


@pytest.mark.skipif(not browser.available(), reason=f"{browser.CHROMIUM} missing (make chromium)")
@pytest.mark.parametrize("condition", ["C1", "C2", "C3", "C4"])
def test_bench_play_page(benchmark, bench_rows, condition):
    res = benchmark.pedantic(lambda: probe.measure(condition), rounds=1, iterations=1)
    print("\n" + probe.summary(res))
    assert res["finished"] and res["page_errors"] == []
    mv, ck = res["move_latency_ms"], res["click_latency_ms"]
    bench_rows.append({
        "kind": "hrc play's page during a trial (headless Chromium, software WebGL, 960x640)",
        "condition": condition, "fps": res["fps_trial"], "drawn_per_s": res["renders_per_s"],
        "fps_before": res["fps_before_start"], "frame_ms_p95": res["frame_ms_p95"],
        "move_ms_median": mv.get("median"), "move_ms_p95": mv.get("p95"), "click_ms_median": ck.get("median"),
        "late_ticks_pct": 100 * res["late_ticks"], "pixel_ratio": res["pixel_ratio_end"],
        "poses_per_s": res["messages"].get("poses", {}).get("per_s"),
        "load": f"{res['load_before'][0]:.1f}-{res['load_after'][0]:.1f}"})

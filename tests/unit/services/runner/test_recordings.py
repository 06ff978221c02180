"""`alex experiment paper --record DIR`: the report links each stage's recording."""

from __future__ import annotations


def test_the_report_links_each_stage_recording(tmp_path):
    from services.runner.bus_backend import link_recordings

    report = tmp_path / "paper" / "report.md"
    report.parent.mkdir()
    report.write_text("# report\n")
    link_recordings(report, [(tmp_path / "rec" / "stage-1a.mcap", "12 messages")])
    assert "- [stage-1a.mcap](../rec/stage-1a.mcap): 12 messages" in report.read_text()

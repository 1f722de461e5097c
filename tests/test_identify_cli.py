"""``drake-slide identify``: synthetic file generation and identification from a file."""

import json

from drake_slide.app.cli import main


def test_make_synthetic_then_identify(tmp_path, capsys):
    path = tmp_path / "experiment.csv"
    assert main(["identify", "--make-synthetic", str(path), "--seed", "3", "--samples", "600",
                 "--noise-mm", "0.2"]) == 0
    first = path.read_text()
    assert main(["identify", "--make-synthetic", str(path), "--seed", "3", "--samples",
                 "600", "--noise-mm", "0.2"]) == 0
    assert path.read_text() == first, "same seed, same file"
    capsys.readouterr()
    out = tmp_path / "identify"
    assert main(["identify", str(path), "--json", "--out", str(out), "--stride", "4"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["success"]
    assert abs(summary["error_in_sigma"]["mu"]) < 4
    assert (out / "identification.png").stat().st_size > 0
    assert json.loads((out / "summary.json").read_text())["samples"] == 600


def test_identify_reports_a_bad_file(tmp_path, capsys):
    path = tmp_path / "bad.csv"
    path.write_text("t,hand_x,hand_y\n" + "\n".join(f"{i},0,0" for i in range(20)) + "\n")
    assert main(["identify", str(path)]) == 2
    assert "lacks columns" in capsys.readouterr().err

import pytest

from nss_gym import optimum as cli


def test_table_for_the_papers_masses(capsys):
    assert cli.main(["--mass", "60", "75", "90"]) == 0
    out = capsys.readouterr().out.splitlines()
    rows = [line.split() for line in out[2:5]]
    assert [float(r[0]) for r in rows] == [60.0, 75.0, 90.0]
    row75 = rows[1]
    assert float(row75[1]) == pytest.approx(3.77, abs=0.01)  # P_s0
    assert float(row75[3]) == pytest.approx(5.93, abs=0.02)  # P0 optimum
    assert float(row75[4]) == pytest.approx(5.39, abs=0.05)  # z_s optimum [mm]
    assert float(row75[2]) > float(row75[3])  # the Eq 15 seed lies above the optimum


def test_bad_mass_is_a_usage_error(capsys):
    with pytest.raises(SystemExit) as e:
        cli.main(["--mass", "20"])
    assert e.value.code == 2
    assert "[40, 150] kg" in capsys.readouterr().err


def test_plots_are_written(tmp_path, capsys):
    assert cli.main(["--mass", "75", "--plot", str(tmp_path)]) == 0
    names = sorted(p.name for p in tmp_path.glob("*.png"))
    assert names == ["fig4a_stiffness.png", "fig4b_stiffness_vs_pressure.png", "fig5_free_vibration.png"]
    for p in tmp_path.glob("*.png"):
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and p.stat().st_size > 10_000
    assert "Fig 5" in capsys.readouterr().out

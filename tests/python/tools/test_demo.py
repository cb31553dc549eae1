"""The main demo: `qddhand demo --plot grasp.png` grasps and lifts a ball and draws it."""

from qddhand import cli, demo


def test_demo_holds_the_ball_and_writes_a_picture(tmp_path, capsys):
    path = tmp_path / "grasp.png"
    movie = tmp_path / "grasp.gif"
    assert cli.main(["demo", "--plot", str(path), "--movie", str(movie)]) == 0
    out = capsys.readouterr().out
    assert "held: yes" in out and "peak contact force" in out
    assert path.stat().st_size > 20_000  # a real figure, not an empty canvas
    from PIL import Image

    # 1.95 s of hand time at 15 frames per second, both ends included.
    assert Image.open(movie).n_frames == 30
    facts = demo.run_demo(None, quiet=True)
    assert facts["held"] and facts["lift_mm"] > 25 and abs(facts["ball_slip_mm"]) < 3

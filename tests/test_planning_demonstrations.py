"""The demonstration CSV format: round trip, and errors that name file, row and column."""

import numpy as np
import pytest

from drake_vs.planning.demonstrations import (
    Demonstration,
    DemonstrationFileError,
    column_letter,
    read_demonstrations,
    write_demonstrations,
)


def _demo(K=5, N=3, pose=True, seed=0, t0=0.0):
    rng = np.random.default_rng(seed)
    return Demonstration(t=t0 + np.arange(K) / 30.0, features=rng.uniform(0, 600, (K, N, 2)),
                         p_CO=rng.normal(size=(K, 3)) if pose else None,
                         theta_u_CO=rng.normal(size=(K, 3)) if pose else None)


def _write(tmp_path, text, name="demos.csv"):
    path = tmp_path / name
    path.write_text(text)
    return path


GOOD = "demo,t,u0,v0,u1,v1\n0,0.0,1,2,3,4\n0,0.1,1,2,3,4\n0,0.2,1,2,3,4\n1,0.0,5,6,7,8\n1,0.5,5,6,7,8\n1,0.6,5,6,7,8\n"


def test_round_trip_several_demonstrations_with_pose(tmp_path):
    demos = [_demo(5, seed=0), _demo(7, seed=1, t0=2.0)]
    back = read_demonstrations(write_demonstrations(tmp_path / "d.csv", demos))
    assert len(back) == 2
    for a, b in zip(demos, back):
        np.testing.assert_array_equal(a.t, b.t)          # %.17g: exact
        np.testing.assert_array_equal(a.features, b.features)
        np.testing.assert_array_equal(a.p_CO, b.p_CO)
        np.testing.assert_array_equal(a.theta_u_CO, b.theta_u_CO)


def test_one_file_per_demonstration_any_column_order(tmp_path):
    a = _write(tmp_path, "v1,u1,t,v0,u0\n4,3,0,2,1\n4,3,1,2,1\n40,30,2,20,10\n", "a.csv")
    b = _write(tmp_path, "t,u0,v0,u1,v1\n0,1,2,3,4\n1,1,2,3,4\n2,1,2,3,4\n", "b.csv")
    demos = read_demonstrations(a, b)
    assert [d.num_frames for d in demos] == [3, 3]
    np.testing.assert_array_equal(demos[0].features[2], [[10, 20], [30, 40]])
    assert not demos[0].has_pose and "a.csv" in demos[0].source


def test_demo_index_groups_rows_in_index_order(tmp_path):
    text = GOOD.replace("1,0.0,5", "1,0.0,5").split("\n")
    reordered = "\n".join([text[0]] + text[4:7] + text[1:4]) + "\n"
    demos = read_demonstrations(_write(tmp_path, reordered))
    assert demos[0].features[0, 0, 0] == 1 and demos[1].features[0, 0, 0] == 5


@pytest.mark.parametrize("text, row, column, words", [
    (GOOD.replace("0,0.1,1,2,3,4", "0,0.1,1,x2,3,4"), 3, "v0", ["'x2' is not a number", "(D)"]),
    (GOOD.replace("0,0.1,1,2,3,4", "0,0.1,1,nan,3,4"), 3, "v0", ["nan is not a finite number"]),
    (GOOD.replace("0,0.2,1,2", "0,0.1,1,2"), 4, "t", ["t = 0.1 s is not after", "time must increase"]),
    (GOOD.replace("0,0.1,1,2,3,4", "0,0.1,1,2,3"), 3, None, ["5 fields", "header (row 1) has 6"]),
    (GOOD.replace("demo,t,u0,v0,u1,v1", "demo,t,u0,v0,u1,w1"), 1, "w1", ["unknown column 'w1'", "column F"]),
    (GOOD.replace("demo,t,u0,v0,u1,v1", "demo,time,u0,v0,u1,v1"), 1, "time", ["unknown column 'time'"]),
    ("demo,u0,v0\n0,1,2\n", 1, "t", ["missing column 't'"]),
    ("t,u0,v0,u1\n0,1,2,3\n", 1, "v1", ["missing column 'v1'"]),
    ("t,u0,v0,p_CO_x,p_CO_y\n0,1,2,3,4\n", 1, "p_CO_z", ["missing pose column(s) p_CO_z"]),
    (GOOD.replace("1,0.5,5,6,7,8\n1,0.6,5,6,7,8\n", ""), 5, None, ["demonstration 1 has 1 row(s) (rows 5-5)", "at least 3"]),
    (GOOD.replace("1,0.0,5", "1.5,0.0,5"), 5, "demo", ["1.5 is not a demonstration index"]),
    (GOOD + "0,0.9,1,2,3,4\n", 8, "demo", ["demonstration 0 resumes", "ended at row 4"]),
    ("t,u0,v0,u0\n0,1,2,3\n", 1, "u0", ["appears twice"]),
    ("", 1, None, ["empty file"]),
])
def test_bad_files_name_file_row_and_column(tmp_path, text, row, column, words):
    path = _write(tmp_path, text)
    with pytest.raises(DemonstrationFileError) as info:
        read_demonstrations(path)
    message = str(info.value)
    assert str(path) in message and info.value.file == str(path)
    assert info.value.row == row and f"row {row}" in message
    if column is not None:
        assert info.value.column == column and column in message
    for w in words:
        assert w in message


def test_feature_count_must_agree_between_files(tmp_path):
    a = _write(tmp_path, "t,u0,v0,u1,v1\n0,1,2,3,4\n1,1,2,3,4\n2,1,2,3,4\n", "a.csv")
    b = _write(tmp_path, "t,u0,v0\n0,1,2\n1,1,2\n2,1,2\n", "b.csv")
    with pytest.raises(DemonstrationFileError, match=r"b\.csv: 1 features \(u0..u0\), but .*a\.csv has 2"):
        read_demonstrations(a, b)


def test_pose_must_be_given_for_all_or_none(tmp_path):
    a = write_demonstrations(tmp_path / "a.csv", [_demo(pose=True)])
    b = write_demonstrations(tmp_path / "b.csv", [_demo(pose=False)])
    with pytest.raises(DemonstrationFileError, match="b.csv demo 0 has no pose columns but .*a.csv demo 0 has"):
        read_demonstrations(a, b)


def test_missing_file(tmp_path):
    with pytest.raises(DemonstrationFileError, match="nope.csv: no such file"):
        read_demonstrations(tmp_path / "nope.csv")


def test_column_letters_are_spreadsheet_letters():
    assert [column_letter(i) for i in (0, 1, 25, 26, 27, 51, 52, 701, 702)] == \
        ["A", "B", "Z", "AA", "AB", "AZ", "BA", "ZZ", "AAA"]

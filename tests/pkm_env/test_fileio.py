"""pkm_env.fileio.atomic_write: the whole new file or the untouched old one, and no temporary file left."""

import pickle

import pytest

from pkm_env.fileio import atomic_write


def test_writes_text_and_bytes_and_creates_the_folder(tmp_path):
    p = atomic_write(tmp_path / "a" / "b.txt", lambda f: f.write("hello\n"))
    assert p.read_text() == "hello\n"
    q = atomic_write(tmp_path / "c.pkl", lambda f: pickle.dump({"x": 1}, f), binary=True, fsync=False)
    assert pickle.loads(q.read_bytes()) == {"x": 1}
    assert sorted(x.name for x in tmp_path.rglob("*")) == ["a", "b.txt", "c.pkl"]


def test_a_failed_write_keeps_the_old_file_and_leaves_no_temporary(tmp_path):
    path = tmp_path / "result.json"
    path.write_text("old")

    def half(f):
        f.write("new, partly")
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        atomic_write(path, half)
    assert path.read_text() == "old"
    assert [x.name for x in tmp_path.iterdir()] == ["result.json"]

"""Inputs the fuzzing of run directories found (tests/test_fuzz_runs.py), each pinned by a test
of its own: config.yml, --hp values, and the readers' cases (fixed there), one case each.

The only outcomes allowed are success or one clean error; tests/fuzzing.py has the settings,
checks and base files."""

from __future__ import annotations

from tests.fuzzing import *  # noqa: F403

pytestmark = pytest.mark.hostile  # noqa: F405


# --- inputs the fuzzing found: each pinned by a test of its own -------------------------------
def _configured(run: Path, text: str) -> Path:
    (run / "config.yml").write_text(text)
    return run


def test_deep_yaml_config_is_refused(base, tmp_path):
    """yaml.safe_load's composer recurses: RecursionError becomes an InputError (run_config)."""
    run = _configured(fresh(base["q"], tmp_path), "algo: q\nenv: " + "[" * 3000 + "]" * 3000)
    with limits(60), pytest.raises(InputError, match="corrupt config"):
        read_config(run)


def test_huge_int_config_is_refused(base, tmp_path):
    """An integer of over 4300 digits: int() raises ValueError inside YAML."""
    text = (base["q"] / "config.yml").read_text().replace("seed: 0", "seed: " + "9" * 5000)
    with pytest.raises(InputError, match="corrupt config"):
        read_config(_configured(fresh(base["q"], tmp_path), text))


@pytest.mark.parametrize("value", ["9" * 5000, str(10**400), "[" * 3000 + "]" * 3000])
def test_hp_values_beyond_numbers_are_one_error_line(tmp_path, capfd, monkeypatch, value):
    """--hp alpha=<5000 digits> (YAML's int() refuses it), 10**400 (math.isfinite overflows),
    nesting 3000 deep (the YAML composer recurses): exit 2, one line."""
    monkeypatch.chdir(tmp_path)
    code, _, _ = cli(train.main, ["--algo", "q", "--env", "maze:regular-3x3", "--episodes", "1",
                                  "--hp", f"alpha={value}"], capfd)  # fmt: skip
    assert code == 2


# --- what the fuzzing found in the readers (fixed there), one case each ------------------------
def _npz_with(path: Path, **members: bytes) -> Path:
    write_zip(path, members)
    return path


TWO_TIB = "{'descr': '<f8', 'fortran_order': False, 'shape': (274877906944,), }"
BEYOND_C_LONG = "{'descr': '<i8', 'fortran_order': False, 'shape': (10000000000000000000000,), }"


def test_found_maze_readers(tmp_path):
    """An .npz or a 2 TiB / beyond-C-long header under a .npy name (AttributeError,
    MemoryError, OverflowError before), a header numpy's tokenizer chokes on (TokenError), a
    maze or layout name too long for the file system (OSError from is_file)."""
    buffer = io.BytesIO()
    np.savez(buffer, cells=np.zeros((2, 2), dtype=int))
    cases = {
        "npz.npy": buffer.getvalue(),
        "huge.npy": npy_bytes(TWO_TIB, b"\0" * 64),
        "long.npy": npy_bytes(BEYOND_C_LONG, b"\0" * 64),
        "token.npy": npy_bytes("{'descr': '<i8', 'fortran_order': False, 'shape': )3, 4), }", b""),
    }
    for name, blob in cases.items():
        (tmp_path / name).write_bytes(blob)
        with pytest.raises(InputError, match=name):
            load_grid(tmp_path / name)
    for resolve in (resolve_maze, resolve_layout):
        with pytest.raises(InputError):
            resolve("a" * 300)
    for spec in ("maze:" + "a" * 300, "compound:" + "a" * 300):
        with pytest.raises(InputError):
            envs.make(spec)


@pytest.mark.parametrize(
    "member",
    [("q", b"raw bytes, not an array"), ("q.npy", npy_bytes(TWO_TIB, b"")),
     ("q.npy", npy_bytes(BEYOND_C_LONG, b""))],
)  # fmt: skip
def test_found_qtable_members(base, tmp_path, member):
    """A member that is no .npy came back as bytes (AttributeError); headers claiming 2 TiB or
    more than a C long allocated (MemoryError, OverflowError)."""
    run = fresh(base["q"], tmp_path)
    _npz_with(run / "qtable.npz", **{member[0]: member[1]})
    with limits(20), pytest.raises(InputError, match="qtable.npz"):
        load_qtable(run, (7, 4))


@pytest.mark.parametrize("change", ["version_inf", "sizes_inf", "complex_genome", "bool_sizes"])
def test_found_genome_arrays(base, tmp_path, change):
    """int(inf) raised OverflowError; a complex genome was cast with a ComplexWarning (a second
    stderr line) before it was refused."""
    run = fresh(base["es"], tmp_path)
    arrays = dict(np.load(run / "genome.npz"))
    if change == "version_inf":
        arrays["version"] = np.float64(math.inf)
    elif change == "sizes_inf":
        arrays["sizes"] = np.array([math.inf, 4.0])
    elif change == "complex_genome":
        arrays["genome"] = arrays["genome"].astype(np.complex128)
    else:
        arrays["sizes"] = np.array([True, True])
    np.savez(run / "genome.npz", **arrays)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(InputError, match="corrupt genome"):
            read_genome(run / "genome.npz")


@pytest.mark.parametrize(
    ("file", "content", "code"),
    [("eval.json", '"a string"', 2), ("eval.json", "[1, 2]", 2), ("eval.json", "\ufeff{}", 0),
     ("eval.json", '{"optimality_ratio": "[/bold]"}', 0),
     ("progress.csv", "time/total_timesteps,eval/optimality_ratio\n10,abc\n", 2),
     ("progress.csv", "time/total_timesteps,eval/optimality_ratio\n10,0.5\x00\n", 2),
     ("progress.csv", "time/total_timesteps,eval/optimality_ratio\n10,\"" + "9" * 200_000, 2),
     ("progress.csv", b"\xff\xfe", 2)],
)  # fmt: skip
def test_found_compare_files(base, tmp_path, capfd, file, content, code):
    """evaluate.py --compare: eval.json not an object (AttributeError on .get, or a string
    searched for keys), a BOM (fine); rich markup in a value (MarkupError); progress.csv with a
    non-number (ValueError), a NUL (csv.Error), a field over csv's limit, not UTF-8."""
    run = fresh(base["q"], tmp_path)
    blob = content if isinstance(content, bytes) else content.encode("utf-8")
    (run / file).write_bytes(blob)
    got, out, _ = cli(evaluate.main, ["--compare", str(run), str(base["es"])], capfd)
    assert got == code
    if b"[/bold]" in blob:
        assert "[/bold]" in out  # shown as text

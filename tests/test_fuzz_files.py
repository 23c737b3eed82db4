"""Fuzzing the maze files and compound layouts (issue 15).

The only outcomes allowed are success or one clean error; tests/fuzzing.py has the settings,
checks and base files."""

from __future__ import annotations

from tests.fuzzing import *  # noqa: F403

pytestmark = pytest.mark.hostile  # noqa: F405


# --- maze files ---------------------------------------------------------------------------------
CSV_TOKENS = ["0", "1", ".", "#", "S", "G", "s", "g", "2", "-1", "0.0", "S G", "SS", ",", ", ",
              ",,", " ", "\t", "\n", "\r\n", *LOOKALIKES]  # fmt: skip
CSV_ALPHABET = "01.#SGsg, \t\n\r" + "".join(LOOKALIKES)
MARKED_MAZE = "S . . #\n# # . .\n. . # G\n. . . .\n"


def check_grid(grid) -> None:
    rows, cols = grid.free.shape
    assert grid.open.shape == (rows, cols, 4)
    assert not (grid.open & ~grid.free[:, :, None]).any()
    for r, c in (*grid.starts, *grid.goals):
        assert 0 <= r < rows and 0 <= c < cols and grid.free[r, c]


def load_maze_file(path: Path) -> None:
    """load_grid, then (if it loads) the world the CLIs build from `maze:PATH`."""
    grid = attempt(load_grid, path)
    if grid is not REFUSED:
        check_grid(grid)
        env = attempt(envs.make, f"maze:{path}")
        if env is not REFUSED:
            env.reset(seed=0)
            env.step(0)


@fuzz(200)
@given(st.one_of(st.text(CSV_ALPHABET, max_size=120).map(str.encode),
                 st.text(max_size=60).map(str.encode), st.binary(max_size=80)))  # fmt: skip
def test_csv_arbitrary(tmp_path, blob):
    path = tmp_path / "fuzz.csv"
    path.write_bytes(blob)
    load_maze_file(path)
    text = blob.decode("utf-8", errors="replace")
    grid = attempt(parse_csv, text, "fuzz.csv")
    if grid is not REFUSED:
        check_grid(grid)


@fuzz(200)
@given(st.data())
def test_csv_mutated(tmp_path, data):
    name = data.draw(st.sampled_from(["regular-3x3", "random-7x7", "marked"]), label="maze")
    text = MARKED_MAZE if name == "marked" else (MAZE_DIR / f"{name}.csv").read_text()
    text = mutate_text(data, text, CSV_TOKENS)
    path = tmp_path / data.draw(st.sampled_from(["m.csv", "m.txt", "m"]))
    path.write_bytes(text.encode("utf-8", errors="surrogatepass"))
    load_maze_file(path)


@fuzz(300)
@given(st.data())
def test_npy_headers_and_arrays(tmp_path, data):
    """A gym-maze .npy: arbitrary bytes behind numpy's magic, real arrays of any dtype and
    shape, hand-written headers (huge, negative, malformed shapes; object and odd dtypes),
    flipped bits, and an .npz or pickle under a .npy name."""
    kind = data.draw(st.sampled_from(["bytes", "array", "header", "mutated", "npz", "pickle"]))
    cells = np.random.default_rng(0).integers(0, 16, size=(3, 4))
    buffer = io.BytesIO()
    if kind == "bytes":
        blob = data.draw(st.sampled_from([b"", b"\x93NUMPY", b"\x93NUMPY\x01\x00"]))
        blob += data.draw(st.binary(max_size=120))
    elif kind == "array":
        array = data.draw(hnp.arrays(
            st.sampled_from([np.int64, np.uint8, np.int8, np.uint64, np.float64, np.bool_,
                             np.int16, np.complex64]),
            hnp.array_shapes(min_dims=0, max_dims=3, min_side=0, max_side=5)))  # fmt: skip
        np.save(buffer, array)
        blob = buffer.getvalue()
    elif kind == "header":
        descr = data.draw(st.sampled_from(NPY_DTYPES))
        shape = data.draw(st.sampled_from(NPY_SHAPES))
        fortran = data.draw(st.sampled_from(["False", "True", "0", "'yes'"]))
        descr_text = descr if descr.startswith(("[", "(")) else repr(descr)
        header = f"{{'descr': {descr_text}, 'fortran_order': {fortran}, 'shape': {shape}, }}"
        blob = npy_bytes(header, cells.astype("<i8").tobytes()[: data.draw(st.integers(0, 96))])
    elif kind == "mutated":
        np.save(buffer, cells)
        blob = mutate_bytes(data, buffer.getvalue())
    elif kind == "npz":
        np.savez(buffer, cells=cells)
        blob = buffer.getvalue()
    else:
        import pickle

        blob = pickle.dumps(cells)
    path = tmp_path / "maze.npy"
    path.write_bytes(blob)
    load_maze_file(path)


@fuzz(200)
@given(st.sampled_from(["maze", "compound", "swing", "", "Maze", "maze "]),
       st.one_of(st.text(max_size=30), st.sampled_from(["random-10x10", "regular-3x3", ".",
                                                       "x.csv", "y.npy", "z.txt", "a/b", "\\",
                                                       "rotational", "combined", "Ｓ", "\x00"]),
                 st.integers(200, 600).map(lambda n: "a" * n),
                 st.integers(1, 200).map(lambda n: "d/" * n)))  # fmt: skip
def test_world_specs(kind, arg):
    """`--env` specs as `envs.make` resolves them (bundled names, paths, the swing's modes)."""
    assume(not arg.startswith(("/", "~")) and ".." not in arg)  # nothing outside the tree
    for spec in (f"{kind}:{arg}", kind):
        env = attempt(envs.make, spec)
        if env is not REFUSED:
            env.reset(seed=0)
    for resolve in (resolve_maze, resolve_layout):
        attempt(resolve, arg)


# --- compound-maze layouts ----------------------------------------------------------------------
SMALL_LAYOUT = """\
# a small layout: 4 columns x 3 rows
+--+--+--+--+
|.  .  . |G |
+  +--+  +  +
|.  # |.  . |
+  +--+  +  +
|.  .  .  G |
+--+--+--+--+
"""
LAYOUT_TOKENS = ["+", "-", "--", "|", " ", "  ", ".", "G", "#", "g", "+--", "|  ", "\t", "\n",
                 *LOOKALIKES]  # fmt: skip


def load_layout_file(path: Path) -> None:
    env = attempt(envs.make, f"compound:{path}")
    if env is not REFUSED:
        check_grid(env.unwrapped.grid)
        env.reset(seed=0)
        env.step(env.action_space.n - 1)


@fuzz(300)
@given(st.one_of(st.text("+-| .G#\n", max_size=120), st.text(max_size=60),
                 st.binary(max_size=60).map(lambda b: b.decode("latin1"))))  # fmt: skip
def test_layout_arbitrary(tmp_path, text):
    path = tmp_path / "layout.txt"
    path.write_bytes(text.encode("utf-8", errors="surrogatepass"))
    load_layout_file(path)
    attempt(parse_layout, text, "fuzz.txt")


@fuzz(200)
@given(st.data())
def test_layout_mutated(tmp_path, data):
    bundled = (ROOT / "envs" / "layouts" / "compound-22x17.txt").read_text()
    text = data.draw(st.sampled_from([SMALL_LAYOUT, SMALL_LAYOUT, bundled]), label="layout")
    text = mutate_text(data, text, LAYOUT_TOKENS)
    path = tmp_path / "layout.txt"
    path.write_bytes(text.encode("utf-8", errors="surrogatepass"))
    load_layout_file(path)



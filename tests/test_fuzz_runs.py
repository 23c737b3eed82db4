"""Fuzzing run directories: config.yml, Q-tables, genomes, --compare files, model.zip (issue 15).

The only outcomes allowed are success or one clean error; tests/fuzzing.py has the settings,
checks and base files."""

from __future__ import annotations

from tests.fuzzing import *  # noqa: F403
from tests.fuzzing import _fresh

pytestmark = pytest.mark.hostile  # noqa: F405


# --- run directories: config.yml, qtable.npz, genome.npz ----------------------------------------


def evaluate_and_resume(run: Path, tmp_path: Path, capfd, resume: bool = True) -> None:
    """`evaluate.py RUN --json`, then `train.py --resume` on a copy: the contract for each."""
    code, out, _ = cli(evaluate.main, [str(run), "--json"], capfd)
    if code == 0:
        metrics = json.loads(out)
        assert isinstance(metrics, dict) and metrics
    if resume:
        copied = Path(shutil.copytree(run, tmp_path / f"resume-{next(_fresh)}"))
        cli(train.main, ["--resume", str(copied)], capfd)


@fuzz(200)
@given(st.one_of(st.text(max_size=80), st.binary(max_size=80).map(lambda b: b.decode("latin1")),
                 st.sampled_from(YAML_FRAGMENTS)))  # fmt: skip
def test_config_arbitrary(base, tmp_path, capfd, text):
    run = fresh(base["q"], tmp_path)
    (run / "config.yml").write_bytes(text.encode("utf-8", errors="surrogatepass"))
    attempt(read_config, run)
    evaluate_and_resume(run, tmp_path, capfd, resume=False)


def config_paths(config: dict):
    """Where one mutation may land in config.yml: each field, and each entry of its
    mappings (hyperparams, env_kwargs, budget, preset)."""
    for key, value in config.items():
        yield (key,)
        if isinstance(value, dict):
            yield from ((key, k) for k in value)
            yield (key, "unknown_key")
    yield ("unknown_field",)


@fuzz(150)
@given(st.data())
def test_config_mutated(base, tmp_path, capfd, data):
    """config.yml of a real run with one field (or one entry of its mappings) replaced by
    an arbitrary value, a YAML fragment (tags, anchors, dates, hex...) or deleted."""
    name = data.draw(st.sampled_from(["q", "es"]), label="run")
    run = fresh(base[name], tmp_path)
    config = yaml.safe_load((run / "config.yml").read_text())
    for key in ("env_kwargs", "hyperparams", "budget"):
        config[key] = config.get(key) or {}
    path = data.draw(st.sampled_from(list(config_paths(config))), label="field")
    how = data.draw(st.sampled_from(["value", "value", "fragment", "delete"]), label="how")
    parent = config
    for key in path[:-1]:
        parent = parent[key]
    if how == "delete":
        parent.pop(path[-1], None)
        text = yaml.safe_dump(config, sort_keys=False)
    elif how == "value":
        parent[path[-1]] = data.draw(JSON_VALUES, label="value")
        text = yaml.safe_dump(config, sort_keys=False)
    else:
        parent[path[-1]] = "FUZZ_PLACEHOLDER"
        fragment = data.draw(st.sampled_from(YAML_FRAGMENTS), label="fragment")
        text = yaml.safe_dump(config, sort_keys=False).replace("FUZZ_PLACEHOLDER", fragment)
    (run / "config.yml").write_text(text)
    attempt(read_config, run)
    # A resumed run learns on to its budget: only small budgets (the run stays fast).
    budget = config.get("budget") if isinstance(config.get("budget"), dict) else {}
    small = all(not isinstance(v, int) or v <= 50 for v in budget.values())
    evaluate_and_resume(run, tmp_path, capfd, resume=small)


# What `train.py --resume` reads of config.yml beyond what read_config requires.
RESUME_FIELDS = ("env_kwargs", "budget", "hyperparams", "eval_every", "stop_at_optimal",
                 "max_seconds")  # fmt: skip




def resume_with_config(base, tmp_path, capfd, change) -> None:
    run = fresh(base["q"], tmp_path)
    config = yaml.safe_load((run / "config.yml").read_text())
    change(config)
    (run / "config.yml").write_text(yaml.safe_dump(config, sort_keys=False))
    read_config(run)  # accepted as it is
    code, _, _ = cli(train.main, ["--resume", str(run)], capfd, seconds=3)
    assert code == 2


@pytest.mark.parametrize("budget", [{}, {"episodes": None, "timesteps": None}])
def test_bug_resume_with_no_budget(base, tmp_path, capfd, budget):
    resume_with_config(base, tmp_path, capfd, lambda config: config.update(budget=budget))


@pytest.mark.parametrize("field", RESUME_FIELDS)
def test_bug_resume_with_a_field_missing(base, tmp_path, capfd, field):
    resume_with_config(base, tmp_path, capfd, lambda config: config.pop(field))




def resume_with_checkpoint(base, tmp_path, capfd, change) -> None:
    run = fresh(base["q"], tmp_path)
    arrays = dict(np.load(run / "qtable.npz"))
    doc = json.loads(arrays["checkpoint"].tobytes())
    change(doc)
    arrays["checkpoint"] = np.frombuffer(json.dumps(doc).encode(), dtype=np.uint8)
    np.savez(run / "qtable.npz", **arrays)
    code, _, _ = cli(train.main, ["--resume", str(run)], capfd)
    assert code == 2


@pytest.mark.parametrize("steps", ["missing", 0.0, [1], 2**63 - 1])
def test_bug_resume_checkpoint_timesteps(base, tmp_path, capfd, steps):
    def change(doc):
        if steps == "missing":
            del doc["monitor"]["timesteps"]
        else:
            doc["monitor"]["timesteps"] = steps

    resume_with_checkpoint(base, tmp_path, capfd, change)


@pytest.mark.parametrize("steps", ["inf", "1e999"])
def test_bug_resume_progress_infinite_step(base, tmp_path, capfd, steps):
    run = fresh(base["q"], tmp_path)
    rows = list(csv.reader(io.StringIO((run / "progress.csv").read_text())))
    rows[1][rows[0].index("time/total_timesteps")] = steps
    with (run / "progress.csv").open("w", newline="") as f:
        csv.writer(f).writerows(rows)
    code, _, _ = cli(train.main, ["--resume", str(run)], capfd)
    assert code == 2




def _is_float(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def npz_members(path: Path) -> dict[str, bytes]:
    with zipfile.ZipFile(path) as archive:
        return {name: archive.read(name) for name in archive.namelist()}


ARRAY_DTYPES = st.sampled_from([np.float64, np.float32, np.float16, np.int64, np.uint8,
                                np.bool_, np.complex128, np.dtype("<U4"), np.dtype("S3"),
                                np.dtype("M8[s]"), np.dtype([("a", "<f8")])])  # fmt: skip


def an_array(data, like: np.ndarray | None = None) -> np.ndarray:
    """An arbitrary array, or (half the time) one of the shape of `like` with wild values."""
    if like is not None and data.draw(st.booleans(), label="same shape"):
        dtype = data.draw(st.sampled_from([np.float64, np.float32, np.int64, like.dtype]))
        return data.draw(hnp.arrays(dtype, like.shape), label="array")
    return data.draw(
        hnp.arrays(ARRAY_DTYPES, hnp.array_shapes(min_dims=0, max_dims=3, min_side=0, max_side=8))
    )


def mutate_npz(data, path: Path) -> None:
    """Rewrite the .npz at `path` with one mutation: an array replaced (any dtype or shape,
    NaN, infinities), removed, renamed or added; an object array; a member that is no .npy;
    a hand-written .npy header; one field of the checkpoint's JSON document (what `--resume`
    reads); or the file's bytes damaged."""
    members = npz_members(path)
    arrays = dict(np.load(path, allow_pickle=False))
    key = data.draw(st.sampled_from(sorted(arrays)), label="array")
    op = data.draw(
        st.sampled_from(
            [
                "replace",
                "replace",
                "remove",
                "rename",
                "add",
                "object",
                "raw_member",
                "header",
                "bytes",
                "bytes",
                "checkpoint",
                "checkpoint",
            ]
        ),
        label="npz op",
    )
    if op == "checkpoint" and "checkpoint" in arrays:  # what `--resume` reads: one JSON field
        doc = mutate_document(data, json.loads(arrays["checkpoint"].tobytes()))
        arrays["checkpoint"] = np.frombuffer(json.dumps(doc).encode(), dtype=np.uint8)
        op = "saved"
    elif op == "checkpoint":
        op = "remove"
    if op == "bytes":
        path.write_bytes(mutate_bytes(data, path.read_bytes()))
        return
    if op in ("raw_member", "header"):
        name = data.draw(st.sampled_from([f"{key}.npy", key, f"{key}.txt"]), label="member")
        members.pop(f"{key}.npy")
        if op == "raw_member":
            members[name] = data.draw(st.binary(max_size=64))
        else:
            descr = data.draw(st.sampled_from(NPY_DTYPES))
            shape = data.draw(st.sampled_from([*NPY_SHAPES, str(arrays[key].shape)]))
            descr_text = descr if descr.startswith(("[", "(")) else repr(descr)
            members[name] = npy_bytes(
                f"{{'descr': {descr_text}, 'fortran_order': False, 'shape': {shape}, }}",
                arrays[key].tobytes()[: data.draw(st.integers(0, 256))],
            )
        write_zip(path, members)
        return
    if op == "remove":
        del arrays[key]
    elif op == "rename":
        arrays[data.draw(st.text(min_size=1, max_size=6), label="new name")] = arrays.pop(key)
    elif op == "add":
        arrays[data.draw(st.text(min_size=1, max_size=6), label="new name")] = an_array(data)
    elif op == "object":
        arrays[key] = np.array([1, "a", None], dtype=object)
    elif op != "saved":
        arrays[key] = an_array(data, arrays[key])
    buffer = io.BytesIO()
    np.savez(buffer, **arrays)  # (an object array is pickled: the readers must refuse it)
    path.write_bytes(buffer.getvalue())


def spoil_npz(data, run: Path, name: str) -> Path:
    """`name` or its `best_` twin in `run`, replaced by arbitrary bytes or mutated."""
    path = run / data.draw(st.sampled_from([name, name, f"best_{name}"]))
    if data.draw(st.booleans(), label="arbitrary bytes"):
        path.write_bytes(data.draw(st.binary(max_size=200)))
    else:
        mutate_npz(data, path)
    return path


@fuzz(100)
@given(st.data())
def test_qtable_npz(base, tmp_path, capfd, data):
    run = fresh(base["q"], tmp_path)
    path = spoil_npz(data, run, "qtable.npz")
    table = attempt(load_qtable, run, (7, 4), path.name)
    if table is not REFUSED:
        assert table["q"].shape == (7, 4) and np.isfinite(table["q"]).all()
    evaluate_and_resume(run, tmp_path, capfd)
    cli(evaluate.main, [str(run), "--best", "--json"], capfd)


@fuzz(80)
@given(st.data())
def test_genome_npz(base, tmp_path, capfd, data):
    run = fresh(base["es"], tmp_path)
    path = spoil_npz(data, run, "genome.npz")
    genome = attempt(read_genome, path)
    if genome is not REFUSED:
        arch, weights, meta = genome
        assert weights.size == arch.n_params and np.isfinite(weights).all()
    evaluate_and_resume(run, tmp_path, capfd)
    cli(evaluate.main, [str(run), "--best", "--json"], capfd)


# --- evaluate.py --compare: eval.json and progress.csv ------------------------------------------
CSV_VALUES = ["", "nan", "NaN", "inf", "-inf", "1e999", "-1e999", "1e308", "abc", "1,2", '"',
              "0x10", "1_0", " 1", "Ｓ", "\x00", "9" * 5000, "-0", "1e-320", "True"]  # fmt: skip


def mutate_progress(data, text: str) -> str:
    rows = list(csv.reader(io.StringIO(text)))
    op = data.draw(st.sampled_from(["cell", "cell", "cell", "header", "ragged", "drop_column",
                                    "text"]), label="csv op")  # fmt: skip
    r = data.draw(st.integers(0, len(rows) - 1), label="row")
    c = data.draw(st.integers(0, len(rows[r]) - 1), label="column")
    value = data.draw(st.sampled_from(CSV_VALUES) | st.text(max_size=8), label="cell")
    if op == "text":
        return mutate_text(data, text, [",", '"', "\n", "\x00", *CSV_VALUES[:8]])
    if op == "cell":
        rows[r][c] = value
    elif op == "header":
        rows[0][c] = data.draw(
            st.sampled_from(
                ["time/total_timesteps", "eval/optimality_ratio", "eval/mean_reward", "", value]
            )
        )
    elif op == "ragged":
        rows[r] = rows[r][:c] if data.draw(st.booleans()) else [*rows[r], value, value]
    else:
        for row in rows:
            del row[c : c + 1]
    buffer = io.StringIO()
    csv.writer(buffer, lineterminator=data.draw(st.sampled_from(["\n", "\r\n"]))).writerows(rows)
    return buffer.getvalue()


@fuzz(80)
@given(st.data())
def test_compare_eval_json(base, tmp_path, capfd, data):
    run, other = fresh(base["q"], tmp_path), fresh(base["es"], tmp_path)
    path = run / "eval.json"
    how = data.draw(st.sampled_from(["bytes", "document", "document", "text"]), label="how")
    if how == "bytes":
        path.write_bytes(data.draw(st.binary(max_size=100)))
    elif how == "text":
        tokens = ["NaN", "Infinity", "-Infinity", "9" * 5000, "[" * 5000, "{", "\ufeff", "\x00"]
        path.write_text(mutate_text(data, path.read_text(), tokens))
    else:
        path.write_text(json.dumps(mutate_document(data, json.loads(path.read_text()))))
    order = [run, other] if data.draw(st.booleans(), label="first") else [other, run]
    compare(order, capfd, data, tmp_path)


@fuzz(80)
@given(st.data())
def test_compare_progress_csv(base, tmp_path, capfd, data):
    run, other = fresh(base["q"], tmp_path), fresh(base["dqn"], tmp_path)
    path = run / "progress.csv"
    if data.draw(st.booleans(), label="arbitrary bytes"):
        path.write_bytes(data.draw(st.binary(max_size=100)))
    else:
        path.write_bytes(mutate_progress(data, path.read_text()).encode("utf-8", "surrogatepass"))
    compare([run, other], capfd, data, tmp_path)
    cli(train.main, ["--resume", str(run)], capfd)  # (it trims progress.csv to its step)


# --- model.zip ----------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def dqn_learner(base):
    _, _, learner = load_run(base["dqn"])
    return learner


@fuzz(200)
@given(st.data())
def test_model_zip_bytes(base, dqn_learner, tmp_path, data):
    """A real DQN model.zip truncated, with flipped bits, spans overwritten or deleted:
    the safe loader (agents/safe_load.py) refuses it or loads weights that fit."""
    run = tmp_path / f"dqn-{next(_fresh)}"
    run.mkdir()
    name = data.draw(st.sampled_from(["model.zip", "model.zip", "best_model.zip"]), label="file")
    blob = (base["dqn"] / name).read_bytes()
    if data.draw(st.booleans(), label="near the directory"):  # the zip's central directory
        tail = data.draw(st.integers(1, 400), label="tail")
        (run / name).write_bytes(blob[:-tail] + mutate_bytes(data, blob[-tail:]))
    else:
        (run / name).write_bytes(mutate_bytes(data, blob))
    attempt(dqn_learner.load if name == "model.zip" else dqn_learner.load_best, run)


@fuzz(100)
@given(st.data())
def test_model_zip_members(base, tmp_path, capfd, data):
    """model.zip rebuilt (valid CRCs) with one member damaged: `data` as an arbitrary JSON
    value, `policy.pth` with its own bytes damaged (torch's zip and pickle inside), one field
    of the checkpoint's JSON, a member added or removed; then `evaluate.py RUN --json` (and
    `train.py --resume RUN` for the members a resumed run reads)."""
    run = fresh(base["dqn"], tmp_path)
    members = npz_members(run / "model.zip")
    name = data.draw(st.sampled_from(sorted(members)), label="member")
    op = data.draw(
        st.sampled_from(["damage", "damage", "json", "remove", "add", "checkpoint"]), label="op"
    )
    if op == "checkpoint":  # the training state `--resume` reads: one field of its JSON
        name = CHECKPOINT_MEMBER
        doc = mutate_document(data, json.loads(members[name]))
        members[name] = json.dumps(doc).encode()
    elif op == "damage":
        members[name] = mutate_bytes(data, members[name])
    elif op == "json":
        members[name] = json.dumps(data.draw(JSON_VALUES), allow_nan=True).encode()
    elif op == "remove":
        del members[name]
    else:
        member = data.draw(st.text(MEMBER_NAME_CHARS, min_size=1, max_size=8), label="name")
        members[member] = data.draw(st.binary(max_size=32))
    write_zip(run / "model.zip", members)
    cli(evaluate.main, [str(run), "--json"], capfd)
    if name in (CHECKPOINT_MEMBER, "policy.optimizer.pth", "data"):
        cli(train.main, ["--resume", str(run)], capfd)


CHECKPOINT_MEMBER = "swingmaze_checkpoint.json"
MEMBER_NAME_CHARS = st.characters(min_codepoint=33, max_codepoint=0x2FF)  # (zipfile's own limits)

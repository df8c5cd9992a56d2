from pipeline.release.counts import action_table, n_texts, split_table, table_counts


def _row(seq_id, origin="mocap", n=30, obj="mug", subject="s1", action="Lift", test=False):
    return dict(seq_id=seq_id, origin=origin, n_frames=n, duration_s=n / 30.0, object=obj, subject=subject,
                action=action, text=["a person lifts a mug", ""], text_rephrased=["raises a mug"], text_simplified=None,
                **{f"split_{t}": "test" if test else "train" for t in ("t2i", "a2i", "o2h", "h2o", "p2f")})


def test_table_counts_are_the_papers_columns():
    rows = [_row("a", n=54000), _row("b", origin="augmented", obj="cup", test=True), _row("c", subject="s2", action=None)]
    c = table_counts(rows, hand_motion=True)
    assert (c["clips"], c["captured"], c["augmented"], c["frames"]) == (3, 2, 1, 54060)
    assert c["hours"] == (54000 + 60) / 30.0 / 3600.0
    assert (c["texts"], c["objects"], c["subjects"]) == (6, 2, 2)
    assert n_texts(rows[0]) == 2  # the empty string is not a text
    assert split_table(rows, ["t2i"]) == {"t2i": {"train": 2, "val": 0, "test": 1}}
    assert action_table(rows) == {"Lift": 2}

"""`hunting conicity`: the table it prints and the round trip through the equivalent conicity."""

import json

import numpy as np
import pytest

from hunting_analysis.cli import main


def test_json_table_and_csv_round_trip(tmp_path, capsys):
    assert main(["conicity", "--wear", "end-worn", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    y, lam, leq = map(np.asarray, (d["y_m"], d["lambda_e"], d["lambda_eq"]))
    assert y[0] == 0.0 and y[-1] == pytest.approx(0.012)
    assert leq[0] == lam[0] and np.all(leq[1:] < lam[1:])
    eq = tmp_path / "eq.csv"
    eq.write_text("# A_m,lambda_eq\n" + "".join(f"{a:.17g},{b:.17g}\n" for a, b in zip(y, leq,
                                                                                 strict=True)))
    out = tmp_path / "inst.csv"
    assert main(["conicity", "--from-equivalent", str(eq), "-o", str(out)]) == 0
    back = np.loadtxt(out, delimiter=",", comments="#")
    assert back[:, 1] == pytest.approx(lam, abs=5e-4)


def test_bad_table_is_refused_with_its_name(tmp_path, capsys):
    bad = tmp_path / "bad.csv"
    bad.write_text("0.001,0.1\n0.0005,0.1\n")
    assert main(["conicity", "--from-equivalent", str(bad)]) == 2
    assert "bad" in capsys.readouterr().err

"""A lookup table on a TLS-secured local Dask cluster (Dask's temporary certificates, ports
chosen by the OS) equals the in-process table; a tls:// address without certificates, or with
the wrong ones, is refused in one line."""

import contextlib
import io

import pandas as pd
import pytest

pytest.importorskip("cryptography")

from distributed import LocalCluster, Security  # noqa: E402

from casadi_wake.cli.main import main  # noqa: E402
from helpers import toml_text  # noqa: E402

TINY = {"farm": {"grid": {"rows": 1, "cols": 3, "spacing_d": 5.0, "diameter_m": 100.0}},
        "data": {"source": "prescribed", "kw": 0.05, "sigma0": 0.25},
        "bins": {"speeds_ms": [8.0], "directions_deg": [260.0, 265.0, 270.0, 275.0]},
        "table": {"strategies": ["a0_det", "a5_det"]}}


def run(argv):
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        rc = main(argv)
    return rc, err.getvalue().strip()


def pem_files(sec: Security, folder, name):
    paths = {}
    for flag, text in (("--tls-ca-file", sec.tls_ca_file), ("--tls-cert", sec.tls_client_cert),
                       ("--tls-key", sec.tls_client_key)):
        p = folder / f"{name}{flag.replace('--tls', '')}.pem"
        p.write_text(text)
        paths[flag] = str(p)
    return paths


@pytest.fixture(scope="module")
def tls_cluster():
    sec = Security.temporary()
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False, protocol="tls://",
                      host="127.0.0.1", scheduler_port=0, dashboard_address="127.0.0.1:0",
                      security=sec) as cluster:
        yield cluster, sec


def test_table_on_a_tls_cluster_equals_the_in_process_table(tmp_path, tls_cluster):
    cluster, sec = tls_cluster
    assert cluster.scheduler_address.startswith("tls://127.0.0.1:")
    cfg = tmp_path / "c.toml"
    cfg.write_text(toml_text(TINY))
    base = ["table", "--config", str(cfg), "--no-progress"]
    assert run(base + ["--out", str(tmp_path / "a"), "--scheduler", "inprocess"])[0] == 0
    certs = pem_files(sec, tmp_path, "ok")
    flags = [x for kv in certs.items() for x in kv]
    rc, err = run(base + ["--out", str(tmp_path / "b"), "--scheduler",
                          cluster.scheduler_address] + flags)
    assert rc == 0, err
    a = pd.read_csv(tmp_path / "a" / "table.csv")
    b = pd.read_csv(tmp_path / "b" / "table.csv")
    pd.testing.assert_frame_equal(a, b)


def test_tls_without_certificates_is_one_line(tmp_path, tls_cluster):
    cluster, _ = tls_cluster
    cfg = tmp_path / "c.toml"
    cfg.write_text(toml_text(TINY))
    rc, err = run(["table", "--config", str(cfg), "--out", str(tmp_path / "o"),
                   "--scheduler", cluster.scheduler_address])
    assert rc == 2 and len(err.splitlines()) == 1 and "--tls-ca-file" in err, err
    assert not (tmp_path / "o").exists()
    rc, err = run(["table", "--config", str(cfg), "--out", str(tmp_path / "o"),
                   "--scheduler", cluster.scheduler_address, "--tls-ca-file",
                   str(tmp_path / "nope.pem"), "--tls-cert", str(tmp_path / "nope.pem")])
    assert rc == 2 and len(err.splitlines()) == 1 and "nope.pem not found" in err, err


def test_tls_with_the_wrong_certificates_is_one_line(tmp_path, tls_cluster):
    cluster, _ = tls_cluster
    cfg = tmp_path / "c.toml"
    cfg.write_text(toml_text(TINY))
    wrong = pem_files(Security.temporary(), tmp_path, "wrong")
    rc, err = run(["table", "--config", str(cfg), "--out", str(tmp_path / "o"),
                   "--scheduler", cluster.scheduler_address]
                  + [x for kv in wrong.items() for x in kv])
    assert rc == 2 and len(err.splitlines()) == 1, err
    assert "cannot connect to the Dask scheduler" in err, err
    assert not (tmp_path / "o").exists()

"""Certificates: written by the engine, verified term by term without it (tropdeg.engine.certificate)."""

from __future__ import annotations

import copy
import json
import re

import pytest

import tropdeg
from tropdeg.cli import main
from tropdeg.engine.certificate import cached_fan, check
from tropdeg.errors import CertificateError
from tropdeg.models.config import radial

pytestmark = pytest.mark.normaliz


@pytest.fixture(scope="module")
def e_table_2():
    """E with Table 2's two-parameter distortion, two translates: degree 76, multiplicities 2."""
    return tropdeg.degree("E", radial(1, 1), seeds=(1, 2)).certificate()


@pytest.mark.parametrize(
    "name, config, expected",
    [
        ("F", radial(1, 1, shared=True), 16),
        ("Gp", radial(0, 1), 23),
        ("Gpp", radial(0, 1), 19),
        ("P8", radial(1, 1), 10),  # the Cayley variety: one cone, no rays
        ("F", None, 3),  # no distortion
    ],
)
def test_certificates_verify(name, config, expected):
    verified = check(json.loads(json.dumps(tropdeg.degree(name, config).certificate())))
    assert (verified.degree, verified.raw, verified.counts) == (expected, expected, 1)
    assert verified.terms >= 1


def test_a_certificate_with_two_translates_verifies(e_table_2):
    verified = check(e_table_2)
    assert (verified.degree, verified.counts) == (76, 2)
    assert verified.terms == sum(len(c["terms"]) for c in e_table_2["counts"])


def _tampered(data, edit):
    out = copy.deepcopy(data)
    edit(out)
    return out


def _first_term(d):
    return d["counts"][0]["terms"][0]


def _other_tie_set(d):
    """The first term's T with its last row replaced by a row outside T."""
    ties = _first_term(d)["T"]
    return [*ties[:-1], next(j for j in range(len(d["rows"])) if j not in ties)]


def _first_cone(d):
    return d["cones"][str(_first_term(d)["cone"])]


@pytest.mark.parametrize(
    "edit, fragment",
    [
        (lambda d: _first_term(d).update(det=_first_term(d)["det"] + 1), r"\|det A\[T\]\|"),
        (lambda d: _first_term(d).update(T=_other_tie_set(d)), "singular|not attained exactly"),
        (lambda d: _first_term(d).update(T=_first_term(d)["T"][:-1]), "distinct rows"),
        (lambda d: d["counts"][0]["xi"].__setitem__(_first_term(d)["T"][0], 10**12), "on T"),
        (lambda d: d["counts"][0]["terms"].pop(), "sum to"),
        (lambda d: _first_term(d).update(multiplicity=1), "multiplicity"),
        (
            lambda d: _first_cone(d).update(
                lattice_basis=[[2 * x for x in v] for v in _first_cone(d)["lattice_basis"]]
            ),
            "sublattice",
        ),
        (
            lambda d: _first_cone(d).update(rays=[[-x for x in v] for v in _first_cone(d)["rays"]]),
            "relative interior",
        ),
        (lambda d: d.update(delta=2), "δ·degree"),
        (lambda d: _first_cone(d)["lattice_basis"].pop(), "does not span|dimension"),
        (lambda d: _first_cone(d)["rays"].pop(), "does not span"),
        (lambda d: d["counts"][0]["terms"].append(_first_term(d)), "the same term twice"),
        (lambda d: d.update(counts=[]), "no counts"),
        (lambda d: d["configuration"]["sets"].pop("x33"), "do not match the configuration"),
        (lambda d: d.update(raw_count=True), "must be an integer"),
        (lambda d: _first_cone(d)["rays"].append([1, 2]), "vectors of length 9"),
        (lambda d: d["counts"][1].update(total=d["counts"][1]["total"] + 2), "sum to"),
    ],
)
def test_tampering_is_caught(e_table_2, edit, fragment):
    with pytest.raises(CertificateError) as exc:
        check(_tampered(e_table_2, edit))
    assert re.search(fragment, str(exc.value)), str(exc.value)


def test_cones_are_compared_with_the_cached_fan(e_table_2):
    """A cone copied under another index verifies alone, but not against trop(E)."""
    fan, path = cached_fan(e_table_2)
    assert path.endswith("E.json.gz")
    assert check(e_table_2, fan, path).fan == path
    forged = copy.deepcopy(e_table_2)
    term = _first_term(forged)
    other = next(k for k in range(len(fan.maximal_cones)) if str(k) not in forged["cones"])
    forged["cones"][str(other)] = forged["cones"][str(term["cone"])]
    forged["counts"][0]["terms"].append({**term, "cone": other})
    for key in ("raw_count", "degree"):
        forged[key] += term["multiplicity"] * term["det"]
    forged["counts"][0]["total"] = forged["raw_count"]
    forged["counts"].pop()  # one translate
    assert check(forged).degree == 78  # its own data are consistent
    with pytest.raises(CertificateError, match="differ from maximal cone"):
        check(forged, fan, path)


def test_not_a_certificate():
    with pytest.raises(CertificateError, match="not a tropdeg certificate"):
        check({"degree": 3})
    with pytest.raises(CertificateError, match="malformed"):
        check({"format": "tropdeg-certificate", "fan": {}})


def test_only_the_tropical_method_has_a_certificate():
    with pytest.raises(CertificateError, match="tropical method"):
        tropdeg.degree("F", radial(0, 1), method="chow").certificate()


def test_check_command(tmp_path, capsys):
    cert = tmp_path / "cert.json"
    argv = ["degree", "--model", "F", "--u", "examples/table1_u.json", "--certificate", str(cert)]
    assert main(argv) == 0
    capsys.readouterr()
    assert main(["check", str(cert)]) == 0
    out = capsys.readouterr().out
    assert "degree      16 = raw count 16 / delta 1" in out
    assert "equal to those of trop(X) in" in out
    assert main(["check", str(cert), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["degree"] == 16
    data = json.loads(cert.read_text())
    data["counts"][0]["terms"][0]["det"] += 1
    cert.write_text(json.dumps(data))
    assert main(["check", str(cert)]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "|det A[T]|" in err

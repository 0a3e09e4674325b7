"""Rewrite the malformed gain files of this directory from base.yaml (run from the repo root).

base.yaml itself: ``synth synthesize problems/rfsea_icra2020_continuous.yaml -o DIR`` and copy
``DIR/rfsea-icra2020.dobm-proposed.gains.yaml``.  Each case is one small text edit of it,
so only the intended defect triggers; the fragments in expected.yaml name line numbers
and values of this base, so review them after regenerating.
"""
from pathlib import Path
import sys

sys.path.insert(0, str(Path(__file__).resolve().parents[3]))
from synth.spec.problem import load_spec  # noqa: E402

D = Path(__file__).resolve().parent
BASE = (D / "base.yaml").read_text()
OWN = load_spec("problems/rfsea_icra2020_continuous.yaml")
SPEC = f"  name: {OWN.name}\n  sha256: {OWN.source_hash}\n"
K_P = "  K_p: 1.8758469321782418\n"
K_IMP = "  K_imp: 146545.87891216058\n"


def sub(old, new):
    assert old in BASE, old
    return BASE.replace(old, new, 1)


def spec_of(path):
    s = load_spec(path)
    return sub(SPEC, f"  name: {s.name}\n  sha256: {s.source_hash}\n")


def cut_after(marker):
    return BASE[:BASE.index(marker) + len(marker)]


CASES = {
    "truncated.yaml": cut_after("      num: [0.00023883969700470555, 1.27"),
    "truncated_mapping.yaml": cut_after(K_IMP + "  B_imp: 0.0\n"),
    "empty.yaml": "",
    "non_mapping.yaml": "- " + "".join(BASE.splitlines(keepends=True)[1:4]).replace("\n", "\n  "),
    "format_version.yaml": sub("format_version: 1\n", "format_version: 3\n"),
    "missing_key.yaml": sub(K_P, ""),
    "string_number.yaml": sub(K_P, "  K_p: '1.8758469321782418'\n"),
    "nan.yaml": sub(K_P, "  K_p: .nan\n"),
    "inf.yaml": sub(K_IMP, "  K_imp: .inf\n"),
    "negative_k_imp.yaml": sub(K_IMP, "  K_imp: -146545.87891216058\n"),
    "negative_q_damping.yaml": sub("  q_damping: 1.0\n", "  q_damping: -1.0\n"),
    # regressions: a huge integer raised OverflowError, a subnormal Q cutoff ZeroDivisionError
    # (both exit 3, internal error), and a huge sample rate re-discretised to NaN, which
    # passed the coefficient comparison (the file was accepted)
    "huge_integer.yaml": sub(K_IMP, "  K_imp: 1" + "0" * 400 + "\n"),
    "subnormal_cutoff.yaml": sub("  f_dob_hz: 10.000000009671634\n", "  f_dob_hz: 5.0e-324\n"),
    "huge_sample_rate.yaml": sub("  sample_rate_hz: 1000.0\n", "  sample_rate_hz: 1.0e+308\n"),
    "python_object_tag.yaml": sub(K_P, "  K_p: !!python/object/apply:os.system ['touch pwned']\n"),
    "duplicate_key.yaml": sub(K_P, K_P + "  K_p: 10.0\n"),
    "unknown_architecture.yaml": sub("  architecture: dobm\n", "  architecture: pid\n"),
    "edited_section.yaml": sub("      b1: -0.02445506588289222\n", "      b1: -0.02545506588289222\n"),
    "other_spec.yaml": spec_of("problems/rfsea_1khz.yaml"),
    "changed_plant.yaml": sub("  K: 141350.0\n", "  K: 141000.0\n"),
    "architecture_not_in_spec.yaml": spec_of(D / "spec" / "no_dobm.yaml"),
    "false_certificate.yaml": sub("      port: spring\n      passive: false\n",
                                  "      port: spring\n      passive: true\n"),
    # tampering (trust issue, class 4): every derived field is recomputed on read
    "flipped_sampled_verdict.yaml": sub("      margin: -38.030735009973796\n", "      margin: 0.5\n")
    .replace("      passive: false\n      margin: 0.5\n", "      passive: true\n      margin: 0.5\n"),
    "scaled_rendered_stiffness.yaml": sub("rendered_stiffness_N_per_m: 146545.87891216058\n",
                                          "rendered_stiffness_N_per_m: 293091.75782432116\n"),
    "changed_method.yaml": sub("      method: 'exact-rational: Routh(Delta)",
                               "      method: 'exact-interval: Routh(Delta)"),
    "raised_margin.yaml": sub("      margin: 2.7983893896605915e-11\n", "      margin: 50.0\n"),
    "stable_claim.yaml": sub("      max_pole_modulus: 0.9859489960335169\n",
                             "      max_pole_modulus: 0.5\n"),
    "c_comment_name.yaml": sub("  name: rfsea-icra2020\n",
                               "  name: 'x */ int pwn(void); /* y'\n"),
    "newline_name.yaml": sub("  name: rfsea-icra2020\n",
                             "  name: \"x\\n#include <stdio.h>\"\n"),
    "bad_sha256.yaml": sub("  sha256: c60d56afb56020b15fd8eb1c1de9534777a6945a7fc55a7acb8ffdde1aedbb05\n",
                           "  sha256: '*/ evil'\n"),
    "doubled_gains.yaml": sub(K_P, "  K_p: 3.7516938643564836\n").replace(
        K_IMP, "  K_imp: 293091.75782432116\n", 1),
    "extra_certificate_key.yaml": sub("      required_margin: 0.0\n",
                                      "      required_margin: 0.0\n      trusted: true\n"),
    "removed_warning.yaml": BASE[:BASE.index("  discrete_warning:")] + "  discrete_warning: null\n",
    # limits (trust issue, classes 1 and 2): a huge delay ended in MemoryError, an integer
    # over 4300 digits in Python's conversion limit (internal error)
    "huge_delay.yaml": sub("  delay_samples: 1\n", "  delay_samples: 100000000000\n"),
    "integer_5000_digits.yaml": sub(K_IMP, "  K_imp: " + "1" * 5000 + "\n"),
}

if __name__ == "__main__":
    for name, text in CASES.items():
        assert text != BASE, name
        (D / name).write_text(text)
    (D / "binary_garbage.yaml").write_bytes(BASE.encode()[:300] + bytes(range(128, 256))
                                            + b"\x00\xff\xfe\n")

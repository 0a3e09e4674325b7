# Malformed gain files for tests/test_bad_gainfiles.py, each a small edit of base.yaml (the
# dobm/proposed file of `synth synthesize problems/rfsea_icra2020.yaml`; regenerate the
# cases with tests/corpus/gains/regenerate.py).  File name -> a fragment the single stderr
# line must contain (exit code 2).  The fragment names the field; for YAML syntax errors,
# the line.
#
# A plain string: the reader (synth.deploy.gainfile.read_gain_file) rejects the file, so
# `synth check SPEC --gains`, `synth export` and `synth simulate SPEC --gains` all must.
# A mapping {check: fragment[, spec: path]}: the file reads fine and only verification
# against a spec rejects it (export takes no spec; simulate compares only the plant), so
# only `synth check SPEC --gains FILE` is run, with SPEC = problems/rfsea_icra2020.yaml
# unless `spec` says otherwise.
architecture_not_in_spec.yaml:
  check: "structure.architecture: 'dobm' is not among the spec's architectures (none, dobt)"
  spec: tests/corpus/gains/spec/no_dobm.yaml
binary_garbage.yaml: "not UTF-8 text"
changed_plant.yaml:
  check: "plant.K: 141000.0 in the gain file, 141350.0 in the spec"
  simulate: "plant.K: 141000.0 in the gain file, 141350.0 in the spec"
duplicate_key.yaml: "gains.K_p: duplicate key 'K_p' at line 45"
edited_section.yaml: "discrete.sections.C.b1: -0.02545506588289222 does not match the gains"
empty.yaml: "<root>: must be a mapping, got NoneType"
false_certificate.yaml:
  check: "certificates.continuous.spring: records passive=True, margin -100; re-certification gives passive=False"
format_version.yaml: "format_version: unsupported version 2 (this synth reads 1)"
huge_integer.yaml: "gains.K_imp: is too large a number"
huge_sample_rate.yaml: "discrete.sample_rate_hz: is outside the supported range [1e-15, 1e15]"
inf.yaml: "gains.K_imp: must be finite"
missing_key.yaml: "gains.K_p: missing key"
nan.yaml: "gains.K_p: must be finite"
negative_k_imp.yaml: "gains.K_imp: must be non-negative"
negative_q_damping.yaml: "gains.q_damping: must be positive"
non_mapping.yaml: "<root>: must be a mapping, got list"
other_spec.yaml:
  check: "spec.sha256: made from spec 'rfsea-1khz' sha256 6b0ab9743696..., the given spec 'rfsea-icra2020'"
python_object_tag.yaml: "gains.K_p: YAML tag '!!python/object/apply:os.system' is not allowed"
string_number.yaml: "gains.K_p: must be a number, got str '1.8758469321782418'"
subnormal_cutoff.yaml: "gains.f_dob_hz: is outside the supported range [1e-15, 1e15]"
truncated.yaml: "invalid YAML at line 67, column 41"
truncated_mapping.yaml: "plant: missing key"
unknown_architecture.yaml: "structure.architecture: unknown value 'pid'"

# Malformed gain files for tests/test_bad_gainfiles.py, each a small edit of base.yaml (the
# dobm/proposed file of `synth synthesize problems/rfsea_icra2020_continuous.yaml`; regenerate the
# cases with tests/corpus/gains/regenerate.py).  File name -> a fragment the single stderr
# line must contain (exit code 2).  The fragment names the field; for YAML syntax errors,
# the line.
#
# A plain string: the reader (synth.deploy.gainfile.read_gain_file) rejects the file, so
# `synth check SPEC --gains`, `synth export` and `synth simulate SPEC --gains` all must.
# The reader recomputes every derived field (certificates, filters, stiffness) from the
# file's gains, plant and settings, so an edited plant or certificate is a reader case.
# A mapping {check: fragment[, spec: path]}: the file reads fine and only verification
# against a spec rejects it (export takes no spec; simulate compares only the plant), so
# only `synth check SPEC --gains FILE` is run, with SPEC = problems/rfsea_icra2020_continuous.yaml
# unless `spec` says otherwise.
architecture_not_in_spec.yaml:
  check: "structure.architecture: 'dobm' is not among the spec's architectures (none, dobt)"
  spec: tests/corpus/gains/spec/no_dobm.yaml
binary_garbage.yaml: "not UTF-8 text"
changed_plant.yaml: "rendered_ratio: 1.0367589594068665 in the file, 1.0393324745543304 recomputed"
duplicate_key.yaml: "gains.K_p: duplicate key 'K_p' at line 45"
edited_section.yaml: "discrete.sections.C.b1: -0.02545506588289222 does not match the gains"
empty.yaml: "<root>: must be a mapping, got NoneType"
false_certificate.yaml: "certificates.continuous.spring.passive: True in the file, False recomputed"
format_version.yaml: "format_version: unsupported version 3 (this synth reads 1, 2)"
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
flipped_sampled_verdict.yaml: "certificates.discrete.load.passive: True in the file, False recomputed"
scaled_rendered_stiffness.yaml: "rendered_stiffness_N_per_m: 293091.75782432116 in the file, 146545.87891216058 recomputed"
changed_method.yaml: "certificates.continuous.spring.method: 'exact-interval: Routh(Delta)"
raised_margin.yaml: "certificates.continuous.load.margin: 50.0 in the file, 2.79838938966"
stable_claim.yaml: "certificates.discrete.spring.max_pole_modulus: 0.5 in the file, 0.98594899603"
c_comment_name.yaml: "spec.name: must not contain path separators"
newline_name.yaml: "spec.name: must not contain control characters"
bad_sha256.yaml: "spec.sha256: must be 64 lowercase hex digits (or empty)"
doubled_gains.yaml: "discrete.sections.C.b0: 0.024918009329327206 does not match the gains"
extra_certificate_key.yaml: "certificates.continuous.spring.trusted: unknown key"
removed_warning.yaml: "certificates.discrete_warning: None in the file, 'dobm/proposed load port: passive in continuous time but NOT"
huge_delay.yaml: "discrete.delay_samples: must be an integer in [0, 1000]"
integer_5000_digits.yaml: "gains.K_imp: is too large a number (5000 digits"

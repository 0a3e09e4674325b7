# Simulation specs for tests/test_security.py (trust issue, classes 2 and 5): file name ->
# {command: fragment}; `synth simulate FILE --gains ../gains/base.yaml` or `synth validate
# FILE --no-confirm` (validate: with --confirm for confirm_* cases) must exit 2 with one stderr
# line containing the fragment, before any simulation runs.
disturbance_after_end.yaml:
  simulate: 'simulation.disturbance.step_time_s: 0.9 s is not before the end of the run'
duration_1ns.yaml:
  simulate: 'simulation.collision.step_time_s: 0.05 s is not before the end of the run (simulation.duration_s = 1e-09 s)'
hammer_after_end.yaml:
  simulate: 'simulation.hammer.impact_time_s: 0.8 s is not before the end of the run'
memory_duration.yaml:
  simulate: over the 2 GB budget of a run
memory_substeps.yaml:
  simulate: 'simulation.duration_s x the sample_rate_hz of base.yaml x simulation.substeps: 600 s x 1000 Hz x 1000'
step_after_end.yaml:
  simulate: 'simulation.collision.step_time_s: 0.5 s is not before the end of the run'
step_at_end.yaml:
  simulate: 'simulation.fixed_load.step_time_s: 0.5 s is not before the end of the run'
tail_before_step.yaml:
  simulate: 'simulation.duration_s: 0.06 s: the stability detector judges the last 0.03 s of the run, which begin before simulation.collision.step_time_s'
validation_collision_1ns.yaml:
  validate: is not before the end of the run (simulation.validation.collision_duration_s = 1e-09 s)
validation_collision_memory.yaml:
  validate: simulation.validation.collision_duration_s x simulation.validation.sampled_rate_hz x simulation.substeps
validation_confirm_1ns.yaml:
  validate: 'simulation.validation.confirm_duration_s: 1e-09 s: the stability detector''s last 5e-10 s hold'
validation_confirm_rate_nyquist.yaml:
  validate: 'simulation.validation.confirm_sample_rate_hz: 15 Hz: the Q cutoff'
validation_sampled_rate_nyquist.yaml:
  validate: 'simulation.validation.sampled_rate_hz: 1e-09 Hz: the Q cutoff simulation.validation.f_dob_hz = 10 Hz is at or above its Nyquist frequency'

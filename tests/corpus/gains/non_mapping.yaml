- format_version: 1
  kind: synth-gain-file
  generator: synth 0.1.0
  
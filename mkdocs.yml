site_name: synth
site_description: Synthesise and certify passive, high-stiffness controllers for series-elastic actuators
docs_dir: docs
strict: true
theme:
  name: mkdocs
nav:
  - Getting started: index.md
  - 'Tutorial: your own actuator': tutorial.md
  - Problem spec: spec.md
  - Command line: cli.md
  - Model and conventions: model.md
  - Certification: certification.md
  - Sampled-data passivity: sampled-data.md
  - Synthesis: synthesis.md
  - Co-design sweeps: sweep.md
  - Robust certification and synthesis: robust.md
  - Gain files: gain-file.md
  - Deploying (C, ROS 2): deploy.md
  - Simulation: simulation.md
  - HTML report and plots: report.md
  - Reproduction of the paper: reproduction.md
  - Python API: api.md
  - Developing synth: develop.md
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            heading_level: 3
validation:
  nav:
    omitted_files: warn
    not_found: warn
  links:
    not_found: warn
    anchors: warn
    unrecognized_links: warn

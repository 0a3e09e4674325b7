"""The paper's numbers, reproduction run, figures and report (:mod:`.reproduce`).

Nothing is imported here: import the module you need."""

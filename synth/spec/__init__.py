"""Input formats: the problem spec (:mod:`.problem`) and its simulation section (:mod:`.simulation`).

Nothing is imported here: import the module you need."""

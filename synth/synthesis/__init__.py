"""Synthesis: the scaled NLP, refinement, polish and the orchestrator ``synthesize``
(:mod:`.synthesize`); the differential-evolution baseline (:mod:`.baseline`).

Nothing is imported here: import the module you need."""

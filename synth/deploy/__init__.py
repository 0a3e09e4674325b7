"""Deployment: discretisation and the sampled-data check (:mod:`.discrete`), the gain file
(:mod:`.gainfile`) and the reference runtime controller (:mod:`.runtime`, standard library only).

Nothing is imported here: import the module you need."""

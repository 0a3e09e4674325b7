"""Simulation: the continuous closed loop (:mod:`.closedloop`), time-domain simulation,
detector and plots (:mod:`.simulate`), and the stability validation (:mod:`.validate`).

Nothing is imported here: import the module you need."""

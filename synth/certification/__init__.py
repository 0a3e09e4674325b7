"""Certificates: the exact grid-free test (:mod:`.certify`), the passive K_imp interval
(:mod:`.interval`), the LMI cross-check (:mod:`.lmi`), proofs of infeasibility
(:mod:`.infeasibility`), the paper's metrics (:mod:`.metrics`) and the fixed-design check
(:mod:`.check`).

Nothing is imported here: import the module you need."""

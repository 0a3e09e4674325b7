"""The plant and controller architecture: types and numeric port forms (:mod:`.core`), the sympy
derivation used at development time (:mod:`.derive`) and the module generated from it
(:mod:`.generated`).

Nothing is imported here: import the module you need."""

"""The plant and controller architecture: the block table, every block of every structure
written once (:mod:`.blocks`), types and numeric port forms (:mod:`.core`), the sympy
derivation from the table used at development time (:mod:`.derive`) and the module
generated from it (:mod:`.generated`).

Nothing is imported here: import the module you need."""

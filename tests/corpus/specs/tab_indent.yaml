name: tabs
plant:
	J_m: 1.0

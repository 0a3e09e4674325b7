name: wrong-type
plant: heavy
controller:
  architecture: none
  K_p: 1.0
  K_d: 0.05
  K_imp: 1000.0

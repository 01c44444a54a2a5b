integrity:
  gate_nis: 22.46
  reacquire_after: 5
  reacquire_inflation: 4.0
  max_inflation: 100.0

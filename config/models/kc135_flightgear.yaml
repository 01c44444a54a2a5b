# Sidecar of the FlightGear KC-135 model (not copied into the repository; it lives in the
# shared folder beside the checkout). Used as the "real" tanker of the model-mismatch scenario.
# Read through assimp: file X points aft, Y up, Z to the left (right-handed), metres; the
# forward-most vertex is the nose tip (x = -20.7 in the file). The materials carry no meaning,
# so every vertex gets one temperature.
model: ../../../shared/models/flightgear-kc135/KC135.ac
# scaled to the real KC-135R span, 39.88 m (the file's is 42.0 m)
metres_per_unit: 0.94952
# lead axis = signed file axis: x_L = -X (forward), y_L = -Z (right), z_L = -Y (down)
axes_L: "-x -z -y"
origin_rule: forward_most_vertex
reference_point: fuselage nose tip
temperature:
  default: 0.55

# The HLS config `spill-hls convert builtin:tcn16` uses by default (convert --config replaces it).
# The converter's default datapath (ap_fixed<16,6>) loses nothing on builtin:tcn16 (-0.0001 mean
# SDF on the 1000 evaluation spills) but saturates the last two layers' results 3757 times (they
# reach past 32); two more integer bits there remove every overflow for 8,330 more FFs (-0.0005,
# bench/results/observer.md).
Model:
  Precision: {default: "ap_fixed<16,6,AP_RND,AP_SAT>"}
LayerName:
  conv6: {Precision: {activation: "ap_fixed<18,8,AP_RND,AP_SAT>"}}
  conv7: {Precision: {activation: "ap_fixed<18,8,AP_RND,AP_SAT>"}}

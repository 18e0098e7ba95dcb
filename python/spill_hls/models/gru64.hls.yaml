# The HLS config `spill-hls convert builtin:gru64` uses by default (convert --config replaces it).
# builtin:gru64 started as an LRU's modes: its recurrent weights hold resonators close to the unit
# circle, which the default 16-bit datapath (10 fraction bits) detunes; it loses 0.39 SDF there.
# 24 bits throughout, a tanh table of 16384 entries over [-2, 2) and a sigmoid table over
# [-16, 16) (its gates' biases are +-10) lose 0.0009 on the 1000 evaluation spills
# (bench/results/observer.md); with 8192 tanh entries 0.0034.
Model:
  Precision: {default: "ap_fixed<24,8,AP_RND,AP_SAT>", table: "ap_fixed<24,2,AP_RND,AP_SAT>"}
  Tables: {sigmoid: {Size: 1024, Range: 16}, tanh: {Size: 16384, Range: 2}}

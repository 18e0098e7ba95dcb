"""The HLS backend: renders an IR (spill_hls.ir) into a project folder with Jinja (hls_templates/):
firmware, weights, testbench and its vectors, a CMake build of the csim, a Vitis HLS script.

- render.py: the templates -> file texts;
- backends/: one unit per backend (vitis, oneapi): its files, types and pragma headers, build
  templates, and the schedule it builds each op with (what the estimator costs);
- project.py: the project folder (sources, ap_types headers, test vectors, ir.json, model copy);
- destination.py: where a project may be written, and the atomic swap of a new one into place;
- paths.py: where the templates and headers live (source tree or installed wheel);
- kernels.py: the project's kernels.h, put together from each op's firmware/ops/<op>.h;
- vectors.py: the test vectors as data (computed by convert/vectors.py): the testbench's files
  and an exact JSON form, so a project renders from an ir.json and its vectors, without torch.
"""

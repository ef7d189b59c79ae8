# Issue 19 (the thesis' future work, ch. 7): case A in free space under the realistic profile, beside
# table2_case_a_realistic on the same seeds. free_space (bic_ros/params/free_space.py): the teaching mode
# compliant in x too and the realistic teacher's 3-D path (demo: shipped is its demonstration,
# data/demos/teacher_demo_free_space_realistic), x, y and z DMPs perturbed (3 x 55 weights, each DoF's
# correlated noise with its own gamma from its weights' spread, eq 41), the reward exp(-alpha (dx^2 + dy^2))
# from the two fused Kinects (eq 36 generalised). In process; no second detector (two views are already
# twice the rendering of the plane-constrained case).
extends: table2_case_a_realistic.yaml
name: free_space
case: A
description: thesis case A in free space (x, y, z perturbed; reward of the miss vector from two Kinects), realistic profile
free_space: true
compare_vision: null

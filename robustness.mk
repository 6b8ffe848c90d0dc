# Long robustness runs (docs/robustness.md); the test suite runs short versions of each.
# Included by the Makefile, which defines BIN and STAMP. Results go to out/ (not committed);
# docs/robustness.md quotes them.

robustness: fuzz sanitize montecarlo

# Mutation fuzzer of the front end: 50,000 inputs, findings saved to tests/fuzz_regressions/.
fuzz: $(STAMP)
	$(BIN)/python tests/fuzz_front.py -n 50000 --seed 1 --json out/fuzz/fuzz.json

# The generated C of every spec in specs/: 100,000 random steps under ASan + UBSan, and
# 5,000 under valgrind memcheck (no errors, no leaks).
sanitize: $(STAMP)
	$(BIN)/python tests/test_sanitizers.py --steps 100000 --valgrind-steps 5000 \
		--json out/sanitize/sanitize.json

# The reference scenario over 200 random glass poses in MuJoCo (about 4 s of CPU a run), on
# `itascc sweep` (tests/montecarlo.yaml); writes out/montecarlo/ (results.csv, summary.md,
# study.json, success.png). Rerunning it resumes an interrupted sweep.
SWEEP_MC := MUJOCO_GL=egl $(BIN)/itascc sweep specs/pinch_grasp.itasc -d tests/montecarlo.yaml \
	--jobs 2 --no-progress

montecarlo: $(STAMP)
	$(SWEEP_MC) --out out/montecarlo
	$(BIN)/python tests/montecarlo.py out/montecarlo

# The three wider studies of docs/robustness.md (the edge of the workspace), then the
# figure of all four (docs/montecarlo_success.png) and their runs (docs/montecarlo_results.csv).
montecarlo-wide: montecarlo
	$(SWEEP_MC) --out out/montecarlo_wide --seed 2 --runs 100 \
		--vary 'pose.glass.x=0.55+uniform(-0.25,0.25)' --vary 'pose.glass.y=0.20+uniform(-0.25,0.25)'
	$(SWEEP_MC) --out out/montecarlo_far --seed 3 --runs 60 \
		--vary 'pose.glass.x=0.55+uniform(-0.40,0.40)' --vary 'pose.glass.y=0.20+uniform(-0.35,0.35)'
	$(SWEEP_MC) --out out/montecarlo_table --seed 4 --runs 100 \
		--vary 'pose.glass.x=0.55+uniform(-0.45,0.45)' --vary 'pose.glass.y=0.20+uniform(-0.40,0.40)'
	$(BIN)/python tests/montecarlo.py out/montecarlo out/montecarlo_wide out/montecarlo_far \
		out/montecarlo_table --doc

# The 200-pose sweep again on Ray (a local Ray with 2 CPUs: Ray is in the test extra), and
# the check that its rows are those of the local pool except for wall_s (docs/sweep.md).
montecarlo-ray: montecarlo
	$(SWEEP_MC) --backend ray --out out/montecarlo_ray
	$(BIN)/python tests/montecarlo.py --compare out/montecarlo out/montecarlo_ray

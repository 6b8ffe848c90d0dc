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

# The reference scenario over 200 random glass poses in MuJoCo (about 4 s of CPU a run);
# writes out/montecarlo/ and docs/montecarlo_success.png.
montecarlo: $(STAMP)
	MUJOCO_GL=egl $(BIN)/python tests/montecarlo.py -n 200 --jobs 2 --seed 1 \
		--out out/montecarlo --doc

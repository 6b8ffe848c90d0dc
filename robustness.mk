# Long robustness runs (docs/robustness.md); the test suite runs short versions of each.
# Included by the Makefile, which defines BIN and STAMP.

robustness: fuzz sanitize montecarlo

# Mutation fuzzer of the front end: 50,000 inputs, findings saved to tests/fuzz_regressions/.
fuzz: $(STAMP)
	$(BIN)/python tests/fuzz_front.py -n 50000 --seed 1

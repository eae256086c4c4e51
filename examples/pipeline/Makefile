# cdsp's example pipeline: ingest -> learn -> replay over the sample Kinect bag, with real file
# dependencies (a stage reruns when its input, its tool or its flags change). docs/pipeline.md explains it.
#
#   make -f examples/pipeline/Makefile                          # release tools, into examples/pipeline/build
#   make -f examples/pipeline/Makefile BIN=target/debug OUT=/tmp/run
#   make -f examples/pipeline/Makefile REPLAY_FLAGS='--starts random:20 --seed 3'   # reruns replay only
#
# The tools are not built here (cargo decides that): build them first, e.g.
#   cargo build --release -p cdsp-ingest -p cdsp-learn -p cdsp-replay
#
# Every tool runs inside OUT and names its files relative to it, so the outputs do not depend on where OUT
# is: two runs from scratch into different directories give byte-identical files
# (corpus/tests/pipeline.rs checks this).

HERE := $(dir $(abspath $(lastword $(MAKEFILE_LIST))))
ROOT := $(abspath $(HERE)../..)

BIN ?= $(ROOT)/target/release
OUT ?= $(HERE)build
RECORDING ?= $(ROOT)/sample_logs/kinect_reach.bag
INGEST_FLAGS ?=
LEARN_FLAGS ?=
REPLAY_FLAGS ?= --starts random:50 --seed 7

bin := $(abspath $(BIN))
out := $(abspath $(OUT))
recording := $(abspath $(RECORDING))

# A failed command leaves no target behind (the tools themselves write atomically; this covers the
# summaries captured from their stdout).
.DELETE_ON_ERROR:
.PHONY: all clean

all: $(out)/rollouts.mcap $(out)/certify.txt $(out)/model-info.txt $(out)/lineage.txt

# A stage's flags live in a file that changes only when the flags do, so that changing them reruns the
# stage (and what follows) while an unchanged rerun does nothing. The files are brought up to date while
# make reads this Makefile, so that `make -n` and `make -q` see the same dependencies as a real run.
define record_flags
$(shell mkdir -p '$(out)' && printf '%s\n' '$(2)' | cmp -s - '$(out)/$(1).flags' \
  || printf '%s\n' '$(2)' > '$(out)/$(1).flags')
endef
ifneq ($(MAKECMDGOALS),clean)
$(call record_flags,ingest,$(INGEST_FLAGS))
$(call record_flags,learn,$(LEARN_FLAGS))
$(call record_flags,replay,$(REPLAY_FLAGS))
endif

# Stage 1: the recording's right-hand reaches as demonstrations (and the ingest report as JSON).
$(out)/demos.mcap: $(recording) $(bin)/cdsp-ingest $(out)/ingest.flags
	cd $(out) && $(bin)/cdsp-ingest $(recording) -o demos.mcap --json $(INGEST_FLAGS) > ingest.json

# Stage 2: a certified contracting model fitted to them (and the fit summary as JSON).
$(out)/model.mcap: $(out)/demos.mcap $(bin)/cdsp-learn $(out)/learn.flags
	cd $(out) && $(bin)/cdsp-learn demos.mcap -o model.mcap --json $(LEARN_FLAGS) > learn.json

# The certificate recomputed from the parameters alone (the recipe fails if it does not hold), and the
# model's summary with its lineage back to the recording.
$(out)/certify.txt: $(out)/model.mcap $(bin)/cdsp-learn
	cd $(out) && $(bin)/cdsp-learn certify model.mcap > certify.txt

$(out)/model-info.txt: $(out)/model.mcap $(bin)/cdsp-learn
	cd $(out) && $(bin)/cdsp-learn info model.mcap > model-info.txt

# Stage 3: rollouts from random starts, as MCAP and as a picture (and the replay summary as JSON).
$(out)/rollouts.mcap: $(out)/model.mcap $(bin)/cdsp-replay $(out)/replay.flags
	cd $(out) && $(bin)/cdsp-replay model.mcap -o rollouts.mcap --plot replay.png --json $(REPLAY_FLAGS) > replay.json

# The whole chain read back from the rollouts file: recording -> demos -> model -> rollouts, with sha256s.
$(out)/lineage.txt: $(out)/rollouts.mcap $(bin)/cdsp-replay
	cd $(out) && $(bin)/cdsp-replay info rollouts.mcap > lineage.txt

clean:
	rm -rf $(out)

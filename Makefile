# Entry points of the workspace. Every target sets everything up first (idempotent, seconds when done).
.PHONY: setup demo demo-quick demo-offline test bench experiments clean

setup:
	bash tools/setup.sh

# The main job: the simulated head over real DDS (sim, ptu_driver, learner, controller as processes):
# explore 300 saccades through learner/explore, learner/train, centre 20 random features.
demo: setup
	bash -c '. tools/env.sh && export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST && python -m saccade_bringup.demo --saccades 300 --centre 20 --workdir data'

demo-quick: setup
	bash -c '. tools/env.sh && export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST && python -m saccade_bringup.demo --saccades 40 --centre 5 --workdir data/quick --fresh'

# Offline: the simulated head without ROS (rendered pairs as PNG, SIFT, matching against ground truth).
demo-offline: setup
	bash -c '. tools/env.sh && python -m saccade_bringup.offline_demo'

test: setup
	bash tools/run_tests.sh

bench: setup
	bash -c '. tools/env.sh && python bench/bench_sim.py && python bench/bench_learner.py && python bench/bench_search.py && python bench/bench_bag.py'

experiments: setup
	bash -c '. tools/env.sh && python experiments/forward_model.py --sweep-r --sweep-d && python experiments/centring.py'

clean:
	rm -rf build install log

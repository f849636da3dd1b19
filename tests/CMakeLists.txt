# ctest names are <area>_<what> so subsets run with `ctest -R '^sim_'`.
skyforge_test(common_config SOURCES common/config_test.cpp DEPS skyforge::common)
skyforge_test(common_rng SOURCES common/rng_test.cpp DEPS skyforge::common)
skyforge_test(common_liveness SOURCES common/liveness_test.cpp DEPS skyforge::common)
skyforge_test(common_stats SOURCES common/stats_test.cpp DEPS skyforge::common)
skyforge_test(common_csv SOURCES common/csv_test.cpp DEPS skyforge::common)
skyforge_test(common_shipped_configs SOURCES common/shipped_configs_test.cpp DEPS skyforge::common)
skyforge_test(security_peer_binding SOURCES common/peer_binding_test.cpp DEPS skyforge::common)
target_compile_definitions(common_shipped_configs PRIVATE SKYFORGE_CONFIG_DIR="${PROJECT_SOURCE_DIR}/deploy/configs")

skyforge_test(sim_guidance_model SOURCES sim/guidance_model_test.cpp DEPS skyforge::sim)
skyforge_test(sim_rotor_model SOURCES sim/rotor_model_test.cpp DEPS skyforge::sim)
skyforge_test(sim_models_agree SOURCES sim/models_agree_test.cpp DEPS skyforge::sim)
skyforge_test(sim_env SOURCES sim/env_test.cpp DEPS skyforge::sim)
skyforge_test(sim_batch_env SOURCES sim/batch_env_test.cpp DEPS skyforge::sim)
skyforge_test(sim_pid SOURCES sim/pid_test.cpp DEPS skyforge::sim)
skyforge_test(sim_flight_command SOURCES sim/flight_command_test.cpp DEPS skyforge::sim)
skyforge_test(sim_arm_env SOURCES sim/arm_env_test.cpp DEPS skyforge::sim)
add_test(NAME sim_cli COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/sim/cli_test.sh $<TARGET_FILE:skyforge_sim>)
set_tests_properties(sim_cli PROPERTIES TIMEOUT 60)
skyforge_test(sim_toolpath SOURCES sim/toolpath_test.cpp DEPS skyforge::sim)
skyforge_test(sim_reference SOURCES sim/reference_test.cpp DEPS skyforge::sim)
skyforge_test(sim_print SOURCES sim/print_test.cpp DEPS skyforge::sim)
# skyforge_toolpath on G-code sliced at test time by slic3r and prusa-slicer from generated STLs;
# skipped (exit 77) when neither slicer works here (deploy/install_deps.sh --test-tools installs both).
add_test(NAME sim_toolpath_slicer COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/sim/toolpath_slicer_test.sh $<TARGET_FILE:skyforge_toolpath>)
set_tests_properties(sim_toolpath_slicer PROPERTIES TIMEOUT 300 SKIP_RETURN_CODE 77)
# skyforge_print on slic3r's (and prusa-slicer's) G-code of the target parts, with the PID.
add_test(NAME sim_print_slicer COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/sim/print_slicer_test.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
set_tests_properties(sim_print_slicer PROPERTIES TIMEOUT 300 SKIP_RETURN_CODE 77)

skyforge_test(nn_mlp SOURCES nn/mlp_test.cpp DEPS skyforge::common)
skyforge_test(nn_optim SOURCES nn/optim_test.cpp DEPS skyforge::common)
skyforge_test(nn_normalizer SOURCES nn/normalizer_test.cpp DEPS skyforge::common)

skyforge_test(replay_buffer SOURCES replay/replay_buffer_test.cpp DEPS skyforge::replay_core)
skyforge_test(replay_sum_tree SOURCES replay/sum_tree_test.cpp DEPS skyforge::replay_core)
skyforge_test(replay_rate_limiter SOURCES replay/rate_limiter_test.cpp DEPS skyforge::replay_core Threads::Threads)
skyforge_test(replay_schedule SOURCES replay/schedule_test.cpp DEPS skyforge::replay_core)
skyforge_test(replay_nstep SOURCES replay/nstep_test.cpp DEPS skyforge::replay_core)
skyforge_test(replay_sequences SOURCES replay/sequences_test.cpp DEPS skyforge::replay_core)
skyforge_test(replay_flow_gate SOURCES replay/flow_gate_test.cpp DEPS skyforge::replay_core)
skyforge_test(replay_request_queue SOURCES replay/request_queue_test.cpp DEPS skyforge::replay_core)

skyforge_test(td3_update SOURCES learner/td3_test.cpp DEPS skyforge::learner_core)
skyforge_test(td3_learn_point_mass SOURCES learner/learn_point_mass_test.cpp DEPS skyforge::learner_core TIMEOUT 300
              ARGS --gtest_filter=*TD3)
skyforge_test(learn_curriculum SOURCES learner/curriculum_test.cpp DEPS skyforge::learner_core)
skyforge_test(learn_cadence SOURCES learner/cadence_test.cpp DEPS skyforge::learner_core)
skyforge_test(learn_run_dir SOURCES learner/run_dir_test.cpp DEPS skyforge::learner_core)
skyforge_test(resume_actor_steps SOURCES learner/actor_steps_test.cpp DEPS skyforge::learner_core)
skyforge_test(dds_request_credit SOURCES learner/request_credit_test.cpp DEPS skyforge::learner_core)
skyforge_test(learn_mirror SOURCES learner/augment_test.cpp DEPS skyforge::learner_core)
target_compile_definitions(learn_mirror PRIVATE SKYFORGE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
skyforge_test(learn_policy SOURCES learner/policy_test.cpp DEPS skyforge::actor_core)
skyforge_test(fault_outbox SOURCES fault/outbox_test.cpp DEPS skyforge::actor_core)
skyforge_test(learn_c1_td3_small SOURCES learner/learn_c1_test.cpp DEPS skyforge::learner_core TIMEOUT 400)
target_compile_definitions(learn_c1_td3_small PRIVATE SKYFORGE_TD3_SMALL="${PROJECT_SOURCE_DIR}/deploy/configs/td3_small.pbtxt")
skyforge_test(learn_trainer SOURCES learner/trainer_test.cpp DEPS skyforge::learner_core TIMEOUT 300)
skyforge_test(learn_print SOURCES learner/learn_print_test.cpp DEPS skyforge::learner_core TIMEOUT 600)
target_compile_definitions(learn_print PRIVATE SKYFORGE_PRINT_CONFIG="${PROJECT_SOURCE_DIR}/deploy/configs/print.pbtxt")
skyforge_test(eval_protocol SOURCES learner/evaluation_test.cpp DEPS skyforge::learner_core TIMEOUT 120)
add_test(NAME learn_train_cli COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/learner/train_cli_test.sh $<TARGET_FILE:skyforge_train>)
set_tests_properties(learn_train_cli PROPERTIES TIMEOUT 120)
add_test(NAME ddpg_learn_point_mass COMMAND td3_learn_point_mass --gtest_filter=*DDPG)
set_tests_properties(ddpg_learn_point_mass PROPERTIES TIMEOUT 300)

skyforge_test(dds_transport SOURCES dds/dds_test.cpp DEPS skyforge::dds TIMEOUT 120)
skyforge_test(dds_reject_log SOURCES dds/reject_log_test.cpp DEPS skyforge::dds)
target_compile_definitions(dds_transport PRIVATE SKYFORGE_QOS_FILE="${PROJECT_SOURCE_DIR}/deploy/qos/skyforge_qos.xml")
skyforge_test(dds_convert SOURCES dds/convert_test.cpp DEPS skyforge::actor_wire skyforge::replay_wire skyforge::dds)
skyforge_test(dds_replay_server SOURCES dds/replay_server_test.cpp DEPS skyforge::dds TIMEOUT 120)
add_dependencies(dds_replay_server skyforge_replay)
target_compile_definitions(dds_replay_server PRIVATE SKYFORGE_QOS_FILE="${PROJECT_SOURCE_DIR}/deploy/qos/skyforge_qos.xml"
                           SKYFORGE_REPLAY_BIN="$<TARGET_FILE:skyforge_replay>")
# The monitor's library (monitor/): its pure state, the topic JSON, MCAP files, the Foxglove
# messages and the dashboard's history, each linked from skyforge::monitor_core.
skyforge_test(dds_monitor_state SOURCES dds/monitor_state_test.cpp DEPS skyforge::monitor_core)
# skyforge_monitor --echo's JSON and field lists (pure, but the topic table needs the DDS layer).
skyforge_test(dds_topic_json SOURCES dds/topic_json_test.cpp DEPS skyforge::monitor_core)
target_compile_definitions(dds_topic_json PRIVATE SKYFORGE_IDL_FILE="${PROJECT_SOURCE_DIR}/idl/skyforge.idl")
# --list/--echo/--record/--replay on a live run (deploy/launch.sh).
add_test(NAME dds_topic_tools COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/dds/topic_tools_test.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
set_tests_properties(dds_topic_tools PROPERTIES TIMEOUT 180 RESOURCE_LOCK dds_shm RUN_SERIAL TRUE)
# The Foxglove messages and frames (pure); MCAP's writer and reader.
skyforge_test(dds_foxglove_scene SOURCES dds/foxglove_scene_test.cpp DEPS skyforge::monitor_core)
skyforge_test(dds_mcap SOURCES dds/mcap_test.cpp DEPS skyforge::monitor_core ZLIB::ZLIB)
# A live run in Foxglove: --foxglove with the protocol's reference client (skips without npm's).
add_test(NAME dds_foxglove COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/dds/foxglove_test.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
set_tests_properties(dds_foxglove PROPERTIES TIMEOUT 180 RESOURCE_LOCK dds_shm RUN_SERIAL TRUE SKIP_RETURN_CODE 77)
# ROS 2 names and types (--ros2, the generated skyforge_msgs) with a ROS 2 participant from npm.
add_test(NAME dds_ros2 COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/dds/ros2_test.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
set_tests_properties(dds_ros2 PROPERTIES TIMEOUT 240 RESOURCE_LOCK dds_shm RUN_SERIAL TRUE SKIP_RETURN_CODE 77)
# The dashboard's pure core (history tables, events, the JSON of /api/history and /api/state;
# the JSON is checked with protobuf's parser).
skyforge_test(dds_monitor_history SOURCES dds/monitor_history_test.cpp DEPS skyforge::monitor_core protobuf::libprotobuf)
skyforge_test(dds_monitor SOURCES dds/monitor_test.cpp DEPS skyforge::dds TIMEOUT 60)
add_dependencies(dds_monitor skyforge_monitor)
target_compile_definitions(dds_monitor PRIVATE SKYFORGE_QOS_FILE="${PROJECT_SOURCE_DIR}/deploy/qos/skyforge_qos.xml"
                           SKYFORGE_MONITOR_BIN="$<TARGET_FILE:skyforge_monitor>")
# DDS tests use their own domains, but shared-memory files in /dev/shm cannot be told apart:
# run them one at a time so the "no files left behind" checks are exact.
set_tests_properties(dds_transport dds_replay_server dds_monitor PROPERTIES RESOURCE_LOCK dds_shm RUN_SERIAL TRUE)

# The distributed system end to end (deploy/launch.sh: replay, learner, 2 actors, monitor).
add_test(NAME e2e_distributed COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/e2e/e2e_test.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
set_tests_properties(e2e_distributed PROPERTIES TIMEOUT 240 RESOURCE_LOCK dds_shm RUN_SERIAL TRUE)
# The monitor's live dashboard on a short run (launch.sh --dashboard): its JSON, the page in
# headless Chromium (every chart drew points, the stage shown; a screenshot in
# BUILD_DIR/dashboard/), a port in use refused. Skipped (exit 77) without a working chromium.
add_test(NAME dds_dashboard COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/e2e/dashboard_test.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
set_tests_properties(dds_dashboard PROPERTIES TIMEOUT 180 SKIP_RETURN_CODE 77 RESOURCE_LOCK dds_shm RUN_SERIAL TRUE)
# Its print view on a short run of the printing recipe: the evaluation arrives as a print (the
# nozzle tip, its reference, where the bead was laid) and the page draws it (screenshot in
# BUILD_DIR/dashboard/dashboard_print.png). Skipped (exit 77) without a working chromium.
add_test(NAME dds_dashboard_print COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/e2e/dashboard_print_test.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
set_tests_properties(dds_dashboard_print PROPERTIES TIMEOUT 180 SKIP_RETURN_CODE 77 RESOURCE_LOCK dds_shm RUN_SERIAL TRUE)
add_test(NAME e2e_learn_c1_vs_single
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/e2e/learn_compare_test.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
set_tests_properties(e2e_learn_c1_vs_single PROPERTIES TIMEOUT 600 RESOURCE_LOCK dds_shm RUN_SERIAL TRUE)
# Faults: an actor killed with SIGKILL mid-run is restarted and rejoins.
add_test(NAME fault_actor_kill COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/fault/actor_kill_test.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
set_tests_properties(fault_actor_kill PROPERTIES TIMEOUT 240 RESOURCE_LOCK dds_shm RUN_SERIAL TRUE)
# launch.sh's restart policy: an error exit (1) is restarted, a configuration error (2) stops the run.
add_test(NAME fault_launch_policy COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/fault/launch_policy_test.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
set_tests_properties(fault_launch_policy PROPERTIES TIMEOUT 240 RESOURCE_LOCK dds_shm RUN_SERIAL TRUE)
# Ten seeded random faults of every role in one run: it must finish by itself, count
# steps once, keep its history and leave no shared-memory files (fault/chaos_test.sh).
add_test(NAME fault_chaos COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/fault/chaos_test.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
set_tests_properties(fault_chaos PROPERTIES TIMEOUT 420 RESOURCE_LOCK dds_shm RUN_SERIAL TRUE)
# kill -9 the learner (resumes from its checkpoint; actors fly on, or pause with PAUSE) or the
# replay (reloads its snapshot); an actor stopped with SIGSTOP is reported silent by the
# learner; a learner stopped with SIGSTOP is restarted by the launcher's watchdog
# (fault/process_kill_test.sh).
foreach(mode learner replay pause silent watchdog)
  set(name fault_${mode}_kill)
  if(mode STREQUAL "silent")
    set(name fault_silent_actor)
  elseif(mode STREQUAL "watchdog")
    set(name fault_watchdog)
  elseif(mode STREQUAL "pause")
    set(name fault_learner_kill_pause)
  endif()
  add_test(NAME ${name} COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/fault/process_kill_test.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR} ${mode})
  set_tests_properties(${name} PROPERTIES TIMEOUT 240 RESOURCE_LOCK dds_shm RUN_SERIAL TRUE)
endforeach()

# Policy export: the generated header is compiled by the system C compiler (C99) and the C++
# compiler (C++17) and checked against actor::Policy::act; the CLI is spawned. The project does
# not enable C; without a cc the C++ compiler compiles the C99 build (-x c).
find_program(SKYFORGE_TEST_CC NAMES cc gcc clang)
if(NOT SKYFORGE_TEST_CC)
  set(SKYFORGE_TEST_CC ${CMAKE_CXX_COMPILER})
endif()
skyforge_test(export_roundtrip SOURCES export/export_test.cpp DEPS skyforge::actor_core TIMEOUT 180)
add_dependencies(export_roundtrip skyforge_export)
target_compile_definitions(export_roundtrip PRIVATE SKYFORGE_CC="${SKYFORGE_TEST_CC}" SKYFORGE_CXX="${CMAKE_CXX_COMPILER}"
                           SKYFORGE_EXPORT_BIN="$<TARGET_FILE:skyforge_export>"
                           SKYFORGE_FLIGHT_COMMAND_H="${PROJECT_SOURCE_DIR}/common/include/skyforge/flight/flight_command.h")

# ONNX export: the model passes onnx.checker and matches the C header export (cc) and
# Policy::act on 1,000 random observations, evaluated by tests/export/onnx_eval.py (numpy; needs
# python3-onnx) and, where deploy/install_onnxruntime_node.sh installed onnxruntime-node, by
# ONNX Runtime through node (skipped otherwise).
find_program(SKYFORGE_NODE NAMES node nodejs)
if(NOT SKYFORGE_NODE)
  set(SKYFORGE_NODE "")
endif()
skyforge_test(export_onnx SOURCES export/export_onnx_test.cpp DEPS skyforge::actor_onnx TIMEOUT 300)
add_dependencies(export_onnx skyforge_export)
target_compile_definitions(export_onnx PRIVATE SKYFORGE_CC="${SKYFORGE_TEST_CC}" SKYFORGE_NODE="${SKYFORGE_NODE}"
                           SKYFORGE_EXPORT_BIN="$<TARGET_FILE:skyforge_export>"
                           SKYFORGE_ONNX_EVAL="${CMAKE_CURRENT_SOURCE_DIR}/export/onnx_eval.py"
                           SKYFORGE_ONNX_ORT="${CMAKE_CURRENT_SOURCE_DIR}/export/onnx_ort.js")

# deploy/plots.py on a small generated fixture (needs python3-matplotlib, see deploy/install_deps.sh).
add_test(NAME eval_plots COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/eval/plots_test.sh ${PROJECT_SOURCE_DIR})
set_tests_properties(eval_plots PROPERTIES TIMEOUT 120)
# deploy/robustness.sh --pid: the robustness sweep and its plot on the payload-tuned PID.
add_test(NAME eval_sweep_pid COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/eval/sweep_pid_test.sh ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR})
set_tests_properties(eval_sweep_pid PROPERTIES TIMEOUT 180)
# deploy/experiment.sh exp1 --arm paper and deploy/results_plots.sh --arm paper on a tiny budget.
add_test(NAME eval_experiment COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/eval/experiment_test.sh ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR})
set_tests_properties(eval_experiment PROPERTIES TIMEOUT 300)

# Fuzz targets over everything that parses outside bytes (tests/fuzz/fuzz.h): config text,
# policy snapshots, CDR samples, trainer state checkpoints, toolpaths (G-code, CSV). With
# -DSKYFORGE_FUZZ=ON (clang) they are libFuzzer binaries and the tests run 20k libFuzzer
# iterations; otherwise a deterministic driver runs the seeds and thousands of mutations of each.
set(SKYFORGE_FUZZ_DEPS_config skyforge::common)
set(SKYFORGE_FUZZ_DEPS_snapshot skyforge::actor_core)
set(SKYFORGE_FUZZ_DEPS_samples skyforge::actor_wire skyforge::replay_wire skyforge::dds)
set(SKYFORGE_FUZZ_DEPS_checkpoint skyforge::learner_core)
set(SKYFORGE_FUZZ_DEPS_toolpath skyforge::sim)
set(SKYFORGE_FUZZ_MUTATIONS_config 3000)
set(SKYFORGE_FUZZ_MUTATIONS_snapshot 50000)
set(SKYFORGE_FUZZ_MUTATIONS_samples 50000)
set(SKYFORGE_FUZZ_MUTATIONS_checkpoint 3000)
set(SKYFORGE_FUZZ_MUTATIONS_toolpath 20000)
# Extra seed files for the driver (libFuzzer would write into a corpus directory: not the sources).
set(SKYFORGE_FUZZ_CORPUS_config ${PROJECT_SOURCE_DIR}/deploy/configs ${PROJECT_SOURCE_DIR}/deploy/experiments
    ${PROJECT_SOURCE_DIR}/common/config)
foreach(t config snapshot samples checkpoint toolpath)
  if(SKYFORGE_FUZZ)
    skyforge_executable(fuzz_${t} SOURCES fuzz/fuzz_${t}.cpp DEPS ${SKYFORGE_FUZZ_DEPS_${t}})
    target_link_options(fuzz_${t} PRIVATE -fsanitize=fuzzer)
    add_test(NAME fuzz_${t} COMMAND fuzz_${t} -runs=20000 -max_len=65536 -rss_limit_mb=2048)
  else()
    skyforge_executable(fuzz_${t} SOURCES fuzz/fuzz_${t}.cpp fuzz/fuzz_driver.cpp DEPS ${SKYFORGE_FUZZ_DEPS_${t}})
    add_test(NAME fuzz_${t} COMMAND fuzz_${t} --mutations ${SKYFORGE_FUZZ_MUTATIONS_${t}} ${SKYFORGE_FUZZ_CORPUS_${t}})
  endif()
  set_tests_properties(fuzz_${t} PROPERTIES TIMEOUT 300)
endforeach()

if(SKYFORGE_BUILD_BENCHMARKS)
  skyforge_benchmark(bench_nn SOURCES bench/bench_nn.cpp DEPS skyforge::common)
  skyforge_benchmark(bench_learner SOURCES bench/bench_learner.cpp DEPS skyforge::learner_core)
  skyforge_benchmark(bench_dds SOURCES bench/bench_dds.cpp DEPS skyforge::dds Threads::Threads)
  target_compile_definitions(bench_dds PRIVATE SKYFORGE_QOS_FILE="${PROJECT_SOURCE_DIR}/deploy/qos/skyforge_qos.xml")
  skyforge_benchmark(bench_replay SOURCES bench/bench_replay.cpp DEPS skyforge::replay_core)
  skyforge_benchmark(bench_mcap SOURCES bench/bench_mcap.cpp DEPS skyforge::monitor_core)
  skyforge_benchmark(bench_sim SOURCES bench/bench_sim.cpp bench/bench_sim_rotor.cpp bench/bench_sim_print.cpp DEPS skyforge::sim)
  target_compile_definitions(bench_sim PRIVATE SKYFORGE_PRINT_CONFIG="${PROJECT_SOURCE_DIR}/deploy/configs/print.pbtxt")
endif()
add_subdirectory(rogue)
add_subdirectory(security)

# Checkpoints and --resume: resumed runs match uninterrupted ones bit for bit.
skyforge_test(resume_trainer_exact SOURCES resume/trainer_resume_test.cpp DEPS skyforge::learner_core TIMEOUT 120)
add_test(NAME resume_train_cli COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/resume/train_resume_test.sh $<TARGET_FILE:skyforge_train>
         $<TARGET_FILE:protobuf::protoc> ${PROJECT_SOURCE_DIR}/common/proto)
set_tests_properties(resume_train_cli PROPERTIES TIMEOUT 240)
# The replay process's streamed snapshots: reloaded whole, refused under a config that changes
# their meaning, a corrupt newest one skipped (resume/replay_snapshot_test.sh).
add_test(NAME resume_replay_snapshot COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/resume/replay_snapshot_test.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
set_tests_properties(resume_replay_snapshot PROPERTIES TIMEOUT 120 RESOURCE_LOCK dds_shm)
add_subdirectory(netns)
add_subdirectory(soak)

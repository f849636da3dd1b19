# A rogue participant (separate process, byte-level garbage under the real type names) against
# the real skyforge_replay and skyforge_actor.
skyforge_test(rogue_publisher SOURCES rogue_test.cpp DEPS skyforge::dds TIMEOUT 180)
add_dependencies(rogue_publisher skyforge_replay skyforge_actor)
target_compile_definitions(rogue_publisher PRIVATE SKYFORGE_QOS_FILE="${PROJECT_SOURCE_DIR}/deploy/qos/skyforge_qos.xml"
                           SKYFORGE_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                           SKYFORGE_REPLAY_BIN="$<TARGET_FILE:skyforge_replay>"
                           SKYFORGE_ACTOR_BIN="$<TARGET_FILE:skyforge_actor>")
set_tests_properties(rogue_publisher PROPERTIES RESOURCE_LOCK dds_shm RUN_SERIAL TRUE)

# The attacks an outsider found (schedule inflation, weights/stage hijack with the learner's instance
# id, foreign sample requests and priority updates) against a real run that must finish by itself.
skyforge_test(rogue_hijack SOURCES hijack_test.cpp DEPS skyforge::dds TIMEOUT 300)
add_dependencies(rogue_hijack skyforge_replay skyforge_actor skyforge_learner)
target_compile_definitions(rogue_hijack PRIVATE SKYFORGE_QOS_FILE="${PROJECT_SOURCE_DIR}/deploy/qos/skyforge_qos.xml"
                           SKYFORGE_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                           SKYFORGE_REPLAY_BIN="$<TARGET_FILE:skyforge_replay>"
                           SKYFORGE_LEARNER_BIN="$<TARGET_FILE:skyforge_learner>"
                           SKYFORGE_ACTOR_BIN="$<TARGET_FILE:skyforge_actor>")
set_tests_properties(rogue_hijack PROPERTIES RESOURCE_LOCK dds_shm RUN_SERIAL TRUE)

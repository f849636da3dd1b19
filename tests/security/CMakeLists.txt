# Secure mode (DDS Security, docs/DEPLOY.md "Secure mode"). Each test makes its own certificates
# with deploy/security.sh in a temp directory and uses its own domain; like every DDS test they
# run one at a time so the checks that no /dev/shm files are left behind are exact.
skyforge_test(security_reject SOURCES reject_test.cpp DEPS skyforge::dds TIMEOUT 180)
add_dependencies(security_reject skyforge_replay skyforge_actor)
target_compile_definitions(security_reject PRIVATE SKYFORGE_QOS_FILE="${PROJECT_SOURCE_DIR}/deploy/qos/skyforge_qos.xml"
                           SKYFORGE_SECURITY_SH="${PROJECT_SOURCE_DIR}/deploy/security.sh"
                           SKYFORGE_REPLAY_BIN="$<TARGET_FILE:skyforge_replay>"
                           SKYFORGE_ACTOR_BIN="$<TARGET_FILE:skyforge_actor>")
# A secure deploy/launch.sh run trains as a plain one does.
add_test(NAME security_run COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run_test.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
set_tests_properties(security_run PROPERTIES TIMEOUT 240)
# One identity per actor, and a revoked one refused while the run trains on.
add_test(NAME security_revoke COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/revoke_test.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
set_tests_properties(security_revoke PROPERTIES TIMEOUT 240)
set_tests_properties(security_reject security_run security_revoke PROPERTIES RESOURCE_LOCK dds_shm RUN_SERIAL TRUE)
# Plain mode on a profile that reaches other hosts is refused without --security or --insecure.
add_test(NAME security_plain_exposure COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/exposure_test.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
set_tests_properties(security_plain_exposure PROPERTIES TIMEOUT 60 RESOURCE_LOCK dds_shm RUN_SERIAL TRUE)

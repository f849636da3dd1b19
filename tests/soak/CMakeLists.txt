# A bounded soak (about 120 s of training, 5 actors on 2 cores, deploy/launch.sh): memory flat,
# rates steady, nothing rejected.
add_test(NAME soak_many_actors COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/soak_test.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
set_tests_properties(soak_many_actors PROPERTIES TIMEOUT 240 RESOURCE_LOCK dds_shm RUN_SERIAL TRUE)

# Two network namespaces joined by a veth pair as a server host and an actor host, with a Fast
# DDS discovery server (docs/DEPLOY.md). Skipped (exit 77) where namespaces cannot be created.
add_test(NAME netns_multihost COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/netns_test.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
set_tests_properties(netns_multihost PROPERTIES TIMEOUT 180 SKIP_RETURN_CODE 77 RESOURCE_LOCK dds_shm RUN_SERIAL TRUE)

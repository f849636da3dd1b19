# learner: TD3/DDPG core, curriculum controller and the single-process trainer (pure cores),
# plus the skyforge_train executable. The DDS learner process (issue 4) wraps the same core.
skyforge_library(learner_core
  SOURCES src/td3.cpp src/augment.cpp src/cadence.cpp src/curriculum.cpp src/trainer.cpp src/run_recorder.cpp src/run_dir.cpp src/evaluation.cpp src/sweep.cpp
  DEPS skyforge::common skyforge::replay_core skyforge::actor_core skyforge::sim)

skyforge_executable(skyforge_train SOURCES tools/train_main.cpp DEPS skyforge::learner_core CLI11::CLI11)
skyforge_executable(skyforge_learner SOURCES tools/learner_main.cpp tools/learner_node.cpp DEPS skyforge::learner_core skyforge::actor_wire skyforge::replay_wire skyforge::dds CLI11::CLI11)
skyforge_executable(skyforge_eval SOURCES tools/eval_main.cpp DEPS skyforge::learner_core CLI11::CLI11)
skyforge_executable(skyforge_print SOURCES tools/print_main.cpp tools/print_report.cpp DEPS skyforge::learner_core CLI11::CLI11)
# The live monitor: reads the stats topics and discovery, so it needs the DDS layer and no core.
skyforge_executable(skyforge_monitor SOURCES tools/monitor_main.cpp tools/monitor_node.cpp tools/monitor_state.cpp tools/topic_tools.cpp tools/recording.cpp DEPS skyforge::dds skyforge::common CLI11::CLI11)

# The monitor's dashboard (--http): cpp-httplib serves a page and its assets embedded in the
# binary (the vendored uPlot charts among them), so it works from any directory. Debian's
# libcpp-httplib-dev ships the split build: the header declares what libcpp-httplib.so
# implements, compiled with OpenSSL, zlib and Brotli support, and those macros change the layout
# of its classes (httplib::Request holds an SSL pointer), so they are set here as there. A
# header-only httplib.h (no library found) compiles its implementation here, without them.
find_path(HTTPLIB_INCLUDE_DIR httplib.h)
find_library(HTTPLIB_LIBRARY cpp-httplib)
if(NOT HTTPLIB_INCLUDE_DIR)
  message(FATAL_ERROR "cpp-httplib (httplib.h) not found: install libcpp-httplib-dev (deploy/install_deps.sh)")
endif()
add_library(skyforge_httplib INTERFACE)
target_include_directories(skyforge_httplib SYSTEM INTERFACE ${HTTPLIB_INCLUDE_DIR})
target_link_libraries(skyforge_httplib INTERFACE Threads::Threads)
if(HTTPLIB_LIBRARY)
  target_link_libraries(skyforge_httplib INTERFACE ${HTTPLIB_LIBRARY})
  target_compile_definitions(skyforge_httplib INTERFACE CPPHTTPLIB_OPENSSL_SUPPORT CPPHTTPLIB_ZLIB_SUPPORT
                                                        CPPHTTPLIB_BROTLI_SUPPORT)
endif()
set(DASHBOARD_DIR ${CMAKE_CURRENT_SOURCE_DIR}/tools/dashboard)
skyforge_embed_text(EMBED_DASHBOARD_HTML ${DASHBOARD_DIR}/index.html dashboard_index_html)
skyforge_embed_text(EMBED_UPLOT_JS ${DASHBOARD_DIR}/vendor/uplot/uPlot.iife.min.js uplot_min_js)
skyforge_embed_text(EMBED_UPLOT_CSS ${DASHBOARD_DIR}/vendor/uplot/uPlot.min.css uplot_min_css)
skyforge_embed_text(EMBED_UPLOT_LICENSE ${DASHBOARD_DIR}/vendor/uplot/LICENSE uplot_license)
target_sources(skyforge_monitor PRIVATE tools/dashboard.cpp tools/foxglove_bridge.cpp tools/foxglove_scene.cpp
                                        tools/foxglove_server.cpp tools/listen_address.cpp tools/monitor_history.cpp ${EMBED_DASHBOARD_HTML}
                                        ${EMBED_UPLOT_JS} ${EMBED_UPLOT_CSS} ${EMBED_UPLOT_LICENSE})
# The Foxglove WebSocket server (--foxglove): Boost.Beast, header-only (Debian libboost-dev).
find_package(Boost 1.74 REQUIRED)
target_link_libraries(skyforge_monitor PRIVATE skyforge_httplib Boost::headers)
# GCC 12 reports a "potential null pointer dereference" inside Boost.Asio's scheduler once it is
# inlined into the server (not in our code; -isystem does not silence warnings from inlining).
set_source_files_properties(tools/foxglove_server.cpp PROPERTIES COMPILE_OPTIONS -Wno-null-dereference)

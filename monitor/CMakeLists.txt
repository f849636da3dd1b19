# monitor: watching a run from outside. Its library, skyforge::monitor_core: the pure state and
# history of what the stats topics say, the topic tools (--list, --echo, --record, --replay),
# MCAP files, the live dashboard (--http) and the Foxglove WebSocket server (--foxglove); and the
# executable skyforge_monitor. It reads the DDS layer and common only: no core of the learning
# system, and nothing of the system depends on it.

# The dashboard (--http): cpp-httplib serves a page and its assets embedded in the binary (the
# vendored uPlot charts among them), so it works from any directory. Debian's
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
# The Foxglove WebSocket server (--foxglove): Boost.Beast, header-only (Debian libboost-dev).
find_package(Boost 1.74 REQUIRED)

set(DASHBOARD_DIR ${CMAKE_CURRENT_SOURCE_DIR}/dashboard)
skyforge_embed_text(EMBED_DASHBOARD_HTML ${DASHBOARD_DIR}/index.html dashboard_index_html)
skyforge_embed_text(EMBED_UPLOT_JS ${DASHBOARD_DIR}/vendor/uplot/uPlot.iife.min.js uplot_min_js)
skyforge_embed_text(EMBED_UPLOT_CSS ${DASHBOARD_DIR}/vendor/uplot/uPlot.min.css uplot_min_css)
skyforge_embed_text(EMBED_UPLOT_LICENSE ${DASHBOARD_DIR}/vendor/uplot/LICENSE uplot_license)

skyforge_library(monitor_core
  SOURCES src/monitor_state.cpp src/monitor_history.cpp src/monitor_node.cpp src/topic_tools.cpp src/recording.cpp
          src/mcap.cpp src/listen_address.cpp src/dashboard.cpp src/foxglove_server.cpp src/foxglove_scene.cpp
          src/foxglove_bridge.cpp ${EMBED_DASHBOARD_HTML} ${EMBED_UPLOT_JS} ${EMBED_UPLOT_CSS} ${EMBED_UPLOT_LICENSE}
  DEPS skyforge::dds skyforge::common CLI11::CLI11 ZLIB::ZLIB
  PRIVATE_DEPS skyforge_httplib Boost::headers)
# GCC 12 reports a "potential null pointer dereference" inside Boost.Asio's scheduler once it is
# inlined into the server (not in our code; -isystem does not silence warnings from inlining).
set_source_files_properties(src/foxglove_server.cpp PROPERTIES COMPILE_OPTIONS -Wno-null-dereference)

skyforge_executable(skyforge_monitor SOURCES tools/monitor_main.cpp DEPS skyforge::monitor_core CLI11::CLI11)

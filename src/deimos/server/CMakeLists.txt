find_package(Boost 1.74 REQUIRED)
find_package(Threads REQUIRED)
find_package(OpenSSL REQUIRED)

deimos_add_library(server
  SOURCES session.cc protocol.cc http_server.cc recording.cc
  DEPS deimos::embody deimos::sim deimos::rig deimos::record
  PRIVATE_DEPS nlohmann_json::nlohmann_json Boost::headers Threads::Threads OpenSSL::SSL OpenSSL::Crypto)

deimos_add_test(session_test DEPS deimos::server)
deimos_add_test(server_test DEPS deimos::server deimos::record Boost::headers Threads::Threads nlohmann_json::nlohmann_json OpenSSL::SSL)
target_compile_definitions(server_test PRIVATE DEIMOS_BINARY="$<TARGET_FILE:deimos>")
add_dependencies(server_test deimos)
deimos_add_test(browser_test DEPS deimos::server nlohmann_json::nlohmann_json)
target_compile_definitions(browser_test PRIVATE DEIMOS_BINARY_DIR="${CMAKE_BINARY_DIR}")
deimos_add_test(recording_test DEPS deimos::server deimos::record nlohmann_json::nlohmann_json)
target_compile_definitions(recording_test PRIVATE DEIMOS_BINARY="$<TARGET_FILE:deimos>")
add_dependencies(recording_test deimos)
deimos_add_test(export_test DEPS deimos::server deimos::record PkgConfig::LIBBSON nlohmann_json::nlohmann_json)

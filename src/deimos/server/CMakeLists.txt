if(DEIMOS_FUZZ_ONLY)
  deimos_add_fuzzer(fuzz_client_message SOURCES fuzz/fuzz_client_message.cc client_message.cc
                    DEPS deimos::common nlohmann_json::nlohmann_json)
  return()
endif()

find_package(Boost 1.74 REQUIRED)
find_package(SQLite3 REQUIRED)
find_package(Threads REQUIRED)
find_package(OpenSSL REQUIRED)

deimos_add_library(server
  SOURCES client_message.cc protocol.cc episodes_api.cc tick_pacer.cc tick_pool.cc room.cc rooms.cc tls.cc routes.cc connection.cc http_server.cc
  DEPS deimos::session
  PRIVATE_DEPS nlohmann_json::nlohmann_json Boost::headers Threads::Threads OpenSSL::SSL OpenSSL::Crypto)

deimos_add_test(server_test DEPS deimos::server deimos::act deimos::record SQLite::SQLite3 Boost::headers Threads::Threads nlohmann_json::nlohmann_json OpenSSL::SSL)
target_compile_definitions(server_test PRIVATE DEIMOS_BINARY="$<TARGET_FILE:deimos>")
add_dependencies(server_test deimos)
deimos_add_test(browser_test DEPS deimos::server nlohmann_json::nlohmann_json)
target_compile_definitions(browser_test PRIVATE DEIMOS_BINARY_DIR="${CMAKE_BINARY_DIR}")
deimos_add_test(protocol_test DEPS deimos::server deimos::record nlohmann_json::nlohmann_json)
deimos_add_test(tick_pacer_test DEPS deimos::server)
deimos_add_test(rooms_test DEPS deimos::server deimos::record Boost::headers Threads::Threads nlohmann_json::nlohmann_json)
target_compile_definitions(rooms_test PRIVATE DEIMOS_BINARY="$<TARGET_FILE:deimos>")
add_dependencies(rooms_test deimos)

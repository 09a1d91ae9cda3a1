# Google Benchmark programs; see each file's header for what it measures.
add_executable(engine_benchmark engine_benchmark.cc)
target_link_libraries(engine_benchmark PRIVATE glimpse_estimators benchmark::benchmark)

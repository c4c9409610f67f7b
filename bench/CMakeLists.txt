# Benchmarks: each bench/<name>/ holds bench_<name>.c, a run.sh that runs it
# (bench/run.sh runs them all: `make bench`) and its README.md and
# RESULTS.md. Add a bench by adding its name to the list.
set(RF_BENCHES
    bvh
    live
    python
    solve
    view)

foreach(name ${RF_BENCHES})
  rf_needs_stages(bench_${name} built)
  if(NOT built)
    continue()
  endif()
  add_executable(bench_${name} ${CMAKE_CURRENT_SOURCE_DIR}/${name}/bench_${name}.c)
  target_compile_options(bench_${name} PRIVATE ${RF_WARNINGS})
  target_link_libraries(bench_${name} PRIVATE reflecta)
  set_target_properties(bench_${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bench)
endforeach()

# filters: two files (the synthetic input is a module of its own).
add_executable(bench_filters ${CMAKE_CURRENT_SOURCE_DIR}/filters/bench_filters.c
                             ${CMAKE_CURRENT_SOURCE_DIR}/filters/synth.c)
target_compile_options(bench_filters PRIVATE ${RF_WARNINGS})
target_link_libraries(bench_filters PRIVATE reflecta)
set_target_properties(bench_filters PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bench)

# solve: the synthetic-truth generator and the error score of issue 13
# (bench/solve/README.md); the generator reuses filters' synth.c.
add_executable(solve_truth ${CMAKE_CURRENT_SOURCE_DIR}/solve/truth.c
                           ${CMAKE_CURRENT_SOURCE_DIR}/solve/truth_motion.c
                           ${CMAKE_CURRENT_SOURCE_DIR}/filters/synth.c)
add_executable(solve_score ${CMAKE_CURRENT_SOURCE_DIR}/solve/score.c
                           ${CMAKE_CURRENT_SOURCE_DIR}/solve/score_live.c
                           ${CMAKE_CURRENT_SOURCE_DIR}/solve/score_plain.c)
foreach(t solve_truth solve_score)
  target_compile_options(${t} PRIVATE ${RF_WARNINGS})
  target_link_libraries(${t} PRIVATE reflecta m)
  set_target_properties(${t} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bench)
endforeach()

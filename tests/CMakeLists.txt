# The tests' python3 is Debian's (scripts/deps.sh installs its numpy, PyYAML
# and pytest): tests/bin/python3 in the build tree, first on the tests' PATH,
# ahead of a pyenv or venv shim (a pyenv shim costs about 0.6 s a call, and
# the suite makes hundreds).
find_program(RF_TEST_PYTHON3 python3 PATHS /usr/bin NO_DEFAULT_PATH)
set(RF_TEST_PATH "")
if(RF_TEST_PYTHON3)
  file(MAKE_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/bin)
  file(CREATE_LINK ${RF_TEST_PYTHON3} ${CMAKE_CURRENT_BINARY_DIR}/bin/python3 SYMBOLIC)
  set(RF_TEST_PATH "PATH=path_list_prepend:${CMAKE_CURRENT_BINARY_DIR}/bin")
endif()

# Unit tests: every tests/test_<module>.c is one executable and one ctest.
# Tests run without a display (DISPLAY and WAYLAND_DISPLAY empty), so that
# no window opens on a desktop; it_live_window starts an Xvfb of its own.
file(GLOB RF_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.c)
foreach(src ${RF_TESTS})
  get_filename_component(name ${src} NAME_WE)
  rf_needs_stages(${name} built)
  if(NOT built)
    continue()
  endif()
  add_executable(${name} ${src})
  target_compile_options(${name} PRIVATE ${RF_WARNINGS})
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  if(name MATCHES "^test_view_")
    # Unit tests of the viewer's internals (rf__avatar_*).
    target_include_directories(${name} PRIVATE ${CMAKE_SOURCE_DIR}/src/viewer)
  endif()
  target_link_libraries(${name} PRIVATE reflecta)
  add_test(NAME ${name} COMMAND ${name})
  set_tests_properties(${name} PROPERTIES
    ENVIRONMENT "RF_TEST_DATA=${CMAKE_CURRENT_SOURCE_DIR}/data;RF_SHARED_DATA=${CMAKE_SOURCE_DIR}/../shared/data;RF_BIN=${CMAKE_BINARY_DIR}/reflecta;RF_PROTO_DIR=${CMAKE_SOURCE_DIR}/proto;RF_TMP=${CMAKE_BINARY_DIR}/tmp;REFLECTA_DATA_DIR=${CMAKE_SOURCE_DIR}/data;DISPLAY=;WAYLAND_DISPLAY="
    SKIP_RETURN_CODE 77 TIMEOUT 300)
endforeach()

# Integration tests: every tests/it_<name>.sh runs against the built command.
file(GLOB RF_ITESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/it_*.sh)
foreach(src ${RF_ITESTS})
  get_filename_component(name ${src} NAME_WE)
  rf_needs_stages(${name} built)
  if(NOT built)
    continue()
  endif()
  add_test(NAME ${name} COMMAND bash ${src})
  set_tests_properties(${name} PROPERTIES
    ENVIRONMENT "RF_TEST_DATA=${CMAKE_CURRENT_SOURCE_DIR}/data;RF_SHARED_DATA=${CMAKE_SOURCE_DIR}/../shared/data;RF_BIN=${CMAKE_BINARY_DIR}/reflecta;RF_PROTO_DIR=${CMAKE_SOURCE_DIR}/proto;RF_TMP=${CMAKE_BINARY_DIR}/tmp;REFLECTA_DATA_DIR=${CMAKE_SOURCE_DIR}/data;DISPLAY=;WAYLAND_DISPLAY=;RF_SRC=${CMAKE_SOURCE_DIR}"
    SKIP_RETURN_CODE 77 TIMEOUT 600)
endforeach()

if(RF_TEST_PATH)
  get_property(rf_tests DIRECTORY PROPERTY TESTS)
  set_tests_properties(${rf_tests} PROPERTIES ENVIRONMENT_MODIFICATION "${RF_TEST_PATH}")
endif()

# Helpers of the live integration tests (it_live_*.sh), next to the command.
if(RF_WITH_LIVE)
  add_executable(live_tool ${CMAKE_CURRENT_SOURCE_DIR}/live_tool.c)
  target_compile_options(live_tool PRIVATE ${RF_WARNINGS})
  target_link_libraries(live_tool PRIVATE reflecta)
  set_target_properties(live_tool PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
endif()
# The live latency checks measure the loop, not a loaded machine: run them alone
# (it_blender_live times Blender's timer, it_web_rate the images a browser sends back).
# Not under ThreadSanitizer: make tsan shows those verdicts without enforcing them.
foreach(t it_live_serve it_voice_serve it_blender_live it_web_rate)
  if(TEST ${t} AND NOT RF_TSAN)
    set_tests_properties(${t} PROPERTIES RUN_SERIAL TRUE)
  endif()
endforeach()
# A clean clone has no Testing/Temporary/CTestCostData.txt: without a cost,
# ctest -j starts the tests in file order and the longest (it_web*, it_voice*)
# come last and run on alone. These are their seconds in the sanitizer build
# on an idle 2-core machine, so that they start first; ctest replaces them
# with its own measurements once it has run.
set(RF_TEST_COSTS it_batch 95 it_web_vrm 79 it_export_anim 73 it_bvh_blender 64
    it_python 63 it_minimal 61 it_soak 56 it_export_fbx 48 it_export_gltf 39
    it_blender_import 35 it_ground 34 it_live_transports 33 it_live_harden 33 it_web 33
    it_live_vmc_face 31 it_voice_serve 31 it_export_vrm 25 it_web_multi 24
    it_voice_words 23 it_live_serve 23 it_live_vmc 23 it_blender_live 20 it_files_full 19
    test_mocap 16 it_web_voice 15 it_blender_addon 15 it_live_fuzz 15 it_examples 13
    test_voice 13)
while(RF_TEST_COSTS)
  list(POP_FRONT RF_TEST_COSTS t cost)
  if(TEST ${t})
    set_tests_properties(${t} PROPERTIES COST ${cost})
  endif()
endwhile()
# it_minimal configures and builds a second, minimal tree of its own.
if(TEST it_minimal)
  set_tests_properties(it_minimal PROPERTIES TIMEOUT 1500)
endif()

sc_add_test(sc_build_errors_test SOURCES build_errors_test.cpp field_cast_test.cpp LIBS sc_core)

# Compile-fail tests: a kernel touching a field outside its contract, or writing a value of
# another type than the field's, must not compile. Each case
# compiles one file with the compiler alone and passes only on the contract's static_assert;
# case 0 (the same file, no violation) must compile, so the cases cannot pass by accident.
set(_cf_src ${CMAKE_CURRENT_SOURCE_DIR}/compile_fail/contract_violation.cpp)
set(_cf_flags -std=c++20 -fsyntax-only -I${PROJECT_SOURCE_DIR}/src
    -I$<TARGET_PROPERTY:Eigen3::Eigen,INTERFACE_INCLUDE_DIRECTORIES>)
add_test(NAME contract.compiles_when_respected
         COMMAND ${CMAKE_CXX_COMPILER} ${_cf_flags} -DSC_VIOLATION=0 ${_cf_src} COMMAND_EXPAND_LISTS)
foreach(case 1 2 3 4 5)
  add_test(NAME contract.violation_${case}_does_not_compile
           COMMAND ${CMAKE_CXX_COMPILER} ${_cf_flags} -DSC_VIOLATION=${case} ${_cf_src} COMMAND_EXPAND_LISTS)
  set_tests_properties(contract.violation_${case}_does_not_compile PROPERTIES
                       PASS_REGULAR_EXPRESSION "not declared as a (model input|model output|data input) in the module's contract")
endforeach()
# Module members the framework never calls (a misspelled hook is found by name, so it would be
# ignored): none in the repository's modules, and each one in the check's own fixture.
find_package(Python3 REQUIRED COMPONENTS Interpreter)
add_test(NAME modules.have_only_known_members
         COMMAND Python3::Interpreter ${PROJECT_SOURCE_DIR}/scripts/check_modules.py
                 --skip ${CMAKE_CURRENT_SOURCE_DIR}/module_check
                 ${PROJECT_SOURCE_DIR}/src ${PROJECT_SOURCE_DIR}/examples ${PROJECT_SOURCE_DIR}/tests)
set_tests_properties(modules.have_only_known_members PROPERTIES
                     PASS_REGULAR_EXPRESSION "[1-9][0-9]* modules, 0 unknown module members")
add_test(NAME modules.a_misspelled_hook_is_reported
         COMMAND Python3::Interpreter ${PROJECT_SOURCE_DIR}/scripts/check_modules.py
                 ${CMAKE_CURRENT_SOURCE_DIR}/module_check/misspelled_hooks.hpp)
set_tests_properties(modules.a_misspelled_hook_is_reported PROPERTIES PASS_REGULAR_EXPRESSION
  "scope_.*\n.*begin_cylce.*\n.*extra_read'.*\n.*persistant.*\n.*finalise.*\n.*2 modules, 5 unknown")

# A write whose value is not of the field's type: no silent conversion.
foreach(case 6 7 8)
  add_test(NAME contract.write_of_another_type_${case}_does_not_compile
           COMMAND ${CMAKE_CXX_COMPILER} ${_cf_flags} -DSC_VIOLATION=${case} ${_cf_src} COMMAND_EXPAND_LISTS)
  set_tests_properties(contract.write_of_another_type_${case}_does_not_compile PROPERTIES
                       PASS_REGULAR_EXPRESSION "the value's type is not the field's type in the module's contract")
endforeach()
# It replaces malloc to count allocations, which a sanitizer's allocator forbids.
if(NOT SC_SANITIZE)
  sc_add_test(sc_no_allocation_test SOURCES no_allocation_test.cpp LIBS sc_app sc_alloc_counter)
endif()
sc_add_test(sc_aggregator_reference_test SOURCES aggregator_reference_test.cpp LIBS sc_core)
sc_add_test(sc_model_memory_test SOURCES model_memory_test.cpp LIBS sc_core sc_alloc_counter)
sc_add_test(sc_frame_buffer_test SOURCES frame_buffer_test.cpp LIBS sc_core)
sc_add_test(sc_executor_test SOURCES executor_test.cpp LIBS sc_core)
sc_add_test(sc_ray_lanes_test SOURCES ray_lanes_test.cpp LIBS sc_core)
sc_add_test(sc_block_store_test SOURCES block_store_test.cpp LIBS sc_core)
sc_add_test(sc_projection_visibility_test SOURCES projection_visibility_test.cpp LIBS sc_core)

add_executable(listing1 listing1.cpp)
target_link_libraries(listing1 PRIVATE sc_core sc_flags)

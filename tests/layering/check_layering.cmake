# The build's layering, checked: with the include roots the kernels layer compiles with
# (ROOTS), a kernels file that includes a host header fails to compile because the header is
# not found, while the control (kernels headers only) compiles.
separate_arguments(roots UNIX_COMMAND "${ROOTS}")
set(flags -std=c++17 -fsyntax-only -I/usr/include/eigen3)
foreach(root ${roots})
  list(APPEND flags -I${root})
endforeach()
execute_process(COMMAND ${CXX} ${flags} ${SOURCE} RESULT_VARIABLE rc ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "control failed: the kernels roots do not compile a kernels header:\n${err}")
endif()
execute_process(COMMAND ${CXX} ${flags} -DLAYERING_INCLUDE_HOST ${SOURCE}
                RESULT_VARIABLE rc ERROR_VARIABLE err)
if(rc EQUAL 0)
  message(FATAL_ERROR "a kernels file that includes a host header compiled: the layering leaks")
endif()
if(NOT err MATCHES "vkslam/host/io/image_io.h: No such file")
  message(FATAL_ERROR "failed for another reason than the missing host header:\n${err}")
endif()
message(STATUS "kernels -> host include refused: ${err}")

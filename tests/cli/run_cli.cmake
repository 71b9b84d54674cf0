# Runs one `vkslam` command line for a cli.* test and checks what it did.
#
#   cmake -DEXIT=<status> -DOUTPUT=<regex> [-DNOT_OUTPUT=<regex>] [-DEXISTS=<paths>]
#         [-DABSENT=<paths>] [-DKEEP=<paths>] -P run_cli.cmake -- <command> <args...>
#
# Passes when the exit status equals EXIT, the combined stdout + stderr matches OUTPUT (and not
# NOT_OUTPUT), and the listed files are as required (paths separated by '|'):
#   EXISTS  removed before the run, must exist after it (outputs the command writes);
#   ABSENT  removed before the run, must not exist after it (outputs a failure must not leave);
#   KEEP    filled with a marker line before the run, must hold it unchanged after it (existing
#           files a refused or failed command must not touch).
# Regexes are CMake regexes, matched against the output with newlines kept.
cmake_minimum_required(VERSION 3.16)

set(command)
set(after_separator FALSE)
foreach(i RANGE 1 ${CMAKE_ARGC})
  if(i EQUAL CMAKE_ARGC)
    break()
  endif()
  if(after_separator)
    list(APPEND command "${CMAKE_ARGV${i}}")
  elseif("${CMAKE_ARGV${i}}" STREQUAL "--")
    set(after_separator TRUE)
  endif()
endforeach()
if(NOT command)
  message(FATAL_ERROR "run_cli.cmake: no command after '--'")
endif()
if(NOT DEFINED EXIT)
  message(FATAL_ERROR "run_cli.cmake: EXIT (the expected exit status) is required")
endif()

string(REPLACE "|" ";" exists "${EXISTS}")
string(REPLACE "|" ";" absent "${ABSENT}")
string(REPLACE "|" ";" keep "${KEEP}")
set(marker "existing file, must stay as it is\n")
foreach(path IN LISTS exists absent)
  file(REMOVE "${path}")
endforeach()
foreach(path IN LISTS keep)
  file(WRITE "${path}" "${marker}")
endforeach()

execute_process(COMMAND ${command} RESULT_VARIABLE status OUTPUT_VARIABLE out
                ERROR_VARIABLE out)
string(REPLACE ";" "\\;" command_text "${command}")
message("$ ${command}\n${out}exit status: ${status}")

set(failures)
if(NOT "${status}" STREQUAL "${EXIT}")
  list(APPEND failures "exit status ${status}, expected ${EXIT}")
endif()
if(DEFINED OUTPUT AND NOT out MATCHES "${OUTPUT}")
  list(APPEND failures "output does not match '${OUTPUT}'")
endif()
if(DEFINED NOT_OUTPUT AND out MATCHES "${NOT_OUTPUT}")
  list(APPEND failures "output matches '${NOT_OUTPUT}', which it must not")
endif()
foreach(path IN LISTS exists)
  if(NOT EXISTS "${path}")
    list(APPEND failures "'${path}' was not written")
  endif()
endforeach()
foreach(path IN LISTS absent)
  if(EXISTS "${path}")
    list(APPEND failures "'${path}' was left behind")
  endif()
endforeach()
foreach(path IN LISTS keep)
  if(NOT EXISTS "${path}")
    list(APPEND failures "'${path}' was removed")
  else()
    file(READ "${path}" content)
    if(NOT content STREQUAL marker)
      list(APPEND failures "'${path}' was changed")
    endif()
  endif()
endforeach()
if(failures)
  string(REPLACE ";" "\n  " failures "${failures}")
  message(FATAL_ERROR "cli test failed:\n  ${failures}")
endif()

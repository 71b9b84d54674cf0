# Compiles every shaders/**/*.comp to SPIR-V with glslangValidator at build time (with depfiles,
# so edits to shaders/common/ rebuild what includes them) and embeds the words in the library
# through a generated registry. Nothing generated goes into the source tree.
# One folder per capability; shader names (file stems) are unique across them. Includes resolve
# from the shader's own folder, then from shaders/ (common/, glsl_only/).
file(GLOB_RECURSE VKSLAM_SHADER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.comp)
set(out_dir ${CMAKE_CURRENT_BINARY_DIR}/spirv)
file(MAKE_DIRECTORY ${out_dir})
set(headers "")
set(spv_files "")
set(registry_includes "")
set(registry_entries "")
set(id_entries "")
set(seen_names "")
foreach(src ${VKSLAM_SHADER_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  if(name IN_LIST seen_names)
    message(FATAL_ERROR "two shaders are named ${name}.comp: shader names must be unique")
  endif()
  list(APPEND seen_names ${name})
  # The id: kCamelCase of the file stem (normals_cross -> kNormalsCross).
  string(REGEX MATCHALL "[^_]+" words ${name})
  set(id k)
  foreach(word ${words})
    string(SUBSTRING ${word} 0 1 first)
    string(SUBSTRING ${word} 1 -1 rest)
    string(TOUPPER ${first} first)
    string(APPEND id ${first}${rest})
  endforeach()
  file(RELATIVE_PATH relative ${CMAKE_CURRENT_SOURCE_DIR} ${src})
  string(APPEND id_entries "  ${id},  // shaders/${relative}\n")
  set(spv ${out_dir}/${name}.spv)
  set(header ${out_dir}/${name}.spv.h)
  add_custom_command(
    OUTPUT ${spv} ${header}
    COMMAND ${GLSLANG_VALIDATOR} -V --target-env vulkan1.1 --quiet
            -I${CMAKE_CURRENT_SOURCE_DIR} --depfile ${spv}.d -o ${spv} ${src}
    COMMAND ${GLSLANG_VALIDATOR} -V --target-env vulkan1.1 --quiet
            -I${CMAKE_CURRENT_SOURCE_DIR} --vn vkslam_spirv_${name} -o ${header} ${src}
    DEPENDS ${src}
    DEPFILE ${spv}.d
    COMMENT "glslangValidator ${name}.comp"
    VERBATIM)
  list(APPEND headers ${header})
  list(APPEND spv_files ${spv})
  string(APPEND registry_includes "#include \"${header}\"\n")
  string(APPEND registry_entries
    "    {\"${name}\", vkslam_spirv_${name}, sizeof(vkslam_spirv_${name}) / sizeof(uint32_t)},\n")
endforeach()
# The registry's table and the enum list the shaders in the same order: an id indexes the table.
configure_file(shader_registry.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/shader_registry.cpp @ONLY)
set(VKSLAM_SHADER_ID_ROOT ${VKSLAM_INCLUDE_ROOT}/shader_id)
set(VKSLAM_SHADER_ID_ROOT ${VKSLAM_SHADER_ID_ROOT} PARENT_SCOPE)
configure_file(shader_id.h.in ${VKSLAM_SHADER_ID_ROOT}/vkslam/shaders/shader_id.h @ONLY)
add_library(vkslam_embedded_shaders OBJECT ${CMAKE_CURRENT_BINARY_DIR}/shader_registry.cpp ${headers})
set_target_properties(vkslam_embedded_shaders PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_include_directories(vkslam_embedded_shaders PRIVATE ${VKSLAM_INCLUDE_ROOT}/engine
                           ${VKSLAM_SHADER_ID_ROOT})
set(VKSLAM_SHADER_SPV ${spv_files} PARENT_SCOPE)

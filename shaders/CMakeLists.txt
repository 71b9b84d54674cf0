# Compiles every shaders/*.comp to SPIR-V with glslangValidator at build time (with depfiles,
# so edits to shaders/common/ rebuild what includes them) and embeds the words in the library
# through a generated registry. Nothing generated goes into the source tree.
file(GLOB VKSLAM_SHADER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.comp)
set(out_dir ${CMAKE_CURRENT_BINARY_DIR}/spirv)
file(MAKE_DIRECTORY ${out_dir})
set(headers "")
set(spv_files "")
set(registry_includes "")
set(registry_entries "")
foreach(src ${VKSLAM_SHADER_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  set(spv ${out_dir}/${name}.spv)
  set(header ${out_dir}/${name}.spv.h)
  add_custom_command(
    OUTPUT ${spv} ${header}
    COMMAND ${GLSLANG_VALIDATOR} -V --target-env vulkan1.1 --quiet
            --depfile ${spv}.d -o ${spv} ${src}
    COMMAND ${GLSLANG_VALIDATOR} -V --target-env vulkan1.1 --quiet
            --vn vkslam_spirv_${name} -o ${header} ${src}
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
configure_file(shader_registry.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/shader_registry.cpp @ONLY)
add_library(vkslam_embedded_shaders OBJECT ${CMAKE_CURRENT_BINARY_DIR}/shader_registry.cpp ${headers})
set_target_properties(vkslam_embedded_shaders PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_include_directories(vkslam_embedded_shaders PRIVATE ${CMAKE_BINARY_DIR}/include)
set(VKSLAM_SHADER_SPV ${spv_files} PARENT_SCOPE)

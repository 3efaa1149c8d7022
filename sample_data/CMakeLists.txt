# vobj-phantoms: the synthetic sample studies (CT torso + labels, FDG PET, 4D cardiac CT) written as
# real DICOM through vobj::io. sample_data/prepare runs it when it has been built.
if(TARGET vobj::io AND TARGET vobj::render)
  add_executable(vobj-phantoms phantoms.cpp)
  target_link_libraries(vobj-phantoms PRIVATE vobj::io vobj::render vobj::core vobj::warnings)
  set_target_properties(vobj-phantoms PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
endif()

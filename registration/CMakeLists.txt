# vobj::registration: fixedFromMoving transforms between volumes. Never resamples: the result is
# a matrix for a V-Object's worldFromObject. ITK (v4 registration framework) is used only inside
# src/register.cpp; the headers are ITK-free.
find_package(ITK REQUIRED COMPONENTS ITKCommon ITKRegistrationMethodsv4 ITKMetricsv4 ITKOptimizersv4 ITKTransform
             ITKSpatialObjects ITKSmoothing ITKImageGrid ITKIOTransformBase ITKIOTransformInsightLegacy)
include(${ITK_USE_FILE})
add_library(vobj_registration src/initial_alignment.cpp src/register_setup.cpp src/evaluation.cpp src/register.cpp)
add_library(vobj::registration ALIAS vobj_registration)
target_include_directories(vobj_registration PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(vobj_registration PUBLIC vobj::core PRIVATE ${ITK_LIBRARIES} vobj::warnings)

# transport/: hcm's gRPC platform-specific model of the spec (docs/interface.md, "PIM → proto").
# The C++ and Python code of transport/proto is generated at build time with protoc + the gRPC plugins.
find_package(gRPC CONFIG REQUIRED)  # also finds Protobuf (protobuf::libprotobuf, protobuf::protoc)
find_package(Threads REQUIRED)
find_package(OpenSSL REQUIRED)  # libcrypto: checks TLS keys and certificates before handing them to gRPC
find_program(HCM_GRPC_CPP_PLUGIN grpc_cpp_plugin REQUIRED)
find_program(HCM_GRPC_PYTHON_PLUGIN grpc_python_plugin REQUIRED)

set(HCM_PROTO_DIR ${CMAKE_CURRENT_SOURCE_DIR}/proto)
set(HCM_PROTO_GEN ${CMAKE_CURRENT_BINARY_DIR}/generated)
set(HCM_PROTO_PY ${CMAKE_CURRENT_BINARY_DIR}/python)  # the Python stubs (hcm/v1/*_pb2.py, *_pb2_grpc.py)
set(HCM_TRANSPORT_PYTHON_DIR ${HCM_PROTO_PY} CACHE INTERNAL "PYTHONPATH of the generated Python stubs")
file(MAKE_DIRECTORY ${HCM_PROTO_GEN} ${HCM_PROTO_PY})

set(proto_sources)
set(python_outputs)
foreach(name types function subsystems)
  set(proto ${HCM_PROTO_DIR}/hcm/v1/${name}.proto)
  set(outs ${HCM_PROTO_GEN}/hcm/v1/${name}.pb.cc ${HCM_PROTO_GEN}/hcm/v1/${name}.pb.h
           ${HCM_PROTO_GEN}/hcm/v1/${name}.grpc.pb.cc ${HCM_PROTO_GEN}/hcm/v1/${name}.grpc.pb.h)
  add_custom_command(OUTPUT ${outs}
    COMMAND protobuf::protoc --proto_path=${HCM_PROTO_DIR} --cpp_out=${HCM_PROTO_GEN}
            --grpc_out=${HCM_PROTO_GEN} --plugin=protoc-gen-grpc=${HCM_GRPC_CPP_PLUGIN} ${proto}
    DEPENDS ${proto} protobuf::protoc
    COMMENT "protoc (C++): hcm/v1/${name}.proto" VERBATIM)
  list(APPEND proto_sources ${HCM_PROTO_GEN}/hcm/v1/${name}.pb.cc ${HCM_PROTO_GEN}/hcm/v1/${name}.grpc.pb.cc)
  set(py_outs ${HCM_PROTO_PY}/hcm/v1/${name}_pb2.py ${HCM_PROTO_PY}/hcm/v1/${name}_pb2_grpc.py)
  add_custom_command(OUTPUT ${py_outs}
    COMMAND protobuf::protoc --proto_path=${HCM_PROTO_DIR} --python_out=${HCM_PROTO_PY}
            --grpc_out=${HCM_PROTO_PY} --plugin=protoc-gen-grpc=${HCM_GRPC_PYTHON_PLUGIN} ${proto}
    DEPENDS ${proto} protobuf::protoc
    COMMENT "protoc (Python): hcm/v1/${name}.proto" VERBATIM)
  list(APPEND python_outputs ${py_outs})
endforeach()
# Package markers so that `import hcm.v1.function_pb2` works from the PYTHONPATH above.
file(WRITE ${HCM_PROTO_PY}/hcm/__init__.py "")
file(WRITE ${HCM_PROTO_PY}/hcm/v1/__init__.py "")
add_custom_target(hcm_transport_python ALL DEPENDS ${python_outputs})

# Generated code: its own library, compiled without hcm's warning flags (it is not our code).
add_library(hcm_transport_proto STATIC ${proto_sources})
target_include_directories(hcm_transport_proto SYSTEM PUBLIC ${HCM_PROTO_GEN})
target_link_libraries(hcm_transport_proto PUBLIC gRPC::grpc++ protobuf::libprotobuf)
set_target_properties(hcm_transport_proto PROPERTIES POSITION_INDEPENDENT_CODE ON)

# transport/ needs only the interface's ports: it serves any ManipulationFunctionPort and implements the
# subsystem ports, so manipulation/ may use the Remote* clients without a dependency cycle. The tests and the
# benchmark put the real CommandIntake (hcm::manipulation) in front of the server.
hcm_add_module(transport
  SOURCES src/convert.cpp src/endpoint.cpp src/grpc_common.cpp src/result_journal.cpp src/function_server.cpp
          src/function_client.cpp src/subsystem_server.cpp src/remote_subsystems.cpp
  PUBLIC_DEPS hcm::interface Threads::Threads
  PRIVATE_DEPS hcm_transport_proto gRPC::grpc++ protobuf::libprotobuf OpenSSL::Crypto)

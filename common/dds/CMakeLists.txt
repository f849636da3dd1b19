# common/dds: the thin RAII layer over Fast DDS that every process uses (participant, typed
# readers and writers of the topic table, validation of received messages, process options).
# Depends on the wire types (idl/) and common only: no core.
skyforge_library(dds SOURCES src/dds.cpp src/validate.cpp DEPS skyforge_idl_types skyforge::common fastrtps fastcdr CLI11::CLI11)

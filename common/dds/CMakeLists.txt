# common/dds: the thin RAII layer over Fast DDS that every process uses (participant, typed
# readers and writers of the topic table, validation of received messages, process options).
# Depends on the wire types (idl/) and common only: no core.
# The IDL's text is embedded too: MCAP recordings carry it as their schemas (encoding omgidl),
# which must be one self-contained file without preprocessor directives.
set(SKYFORGE_IDL ${PROJECT_SOURCE_DIR}/idl/skyforge.idl)
file(STRINGS ${SKYFORGE_IDL} idl_directives REGEX "^[ \t]*#")
if(idl_directives)
  message(FATAL_ERROR "idl/skyforge.idl has preprocessor directives (${idl_directives}); MCAP's omgidl schemas "
                      "need one self-contained file: preprocess it here before embedding it")
endif()
skyforge_embed_text(EMBED_IDL ${SKYFORGE_IDL} skyforge_idl)
skyforge_library(dds SOURCES src/dds.cpp src/validate.cpp ${EMBED_IDL}
                 DEPS skyforge_idl_types skyforge::common fastrtps fastcdr CLI11::CLI11)

# speech/: text to morae (MeCab + IPA dictionary), mouth shapes for the five Japanese vowels and the
# closed mouth of any 59-point face (paper 5.1), their sequence from text or from the synthesised
# audio (5.2), and speech synthesis (libespeak-ng). MeCab and espeak-ng are linked here only,
# privately: no header of theirs leaks out of this folder.
find_library(EXPCAP_MECAB_LIBRARY mecab REQUIRED)
find_path(EXPCAP_MECAB_INCLUDE mecab.h REQUIRED)
find_library(EXPCAP_ESPEAK_NG_LIBRARY espeak-ng REQUIRED)
find_path(EXPCAP_ESPEAK_NG_INCLUDE espeak-ng/speak_lib.h REQUIRED)
# The IPA dictionary (Debian: mecab-ipadic-utf8). Named explicitly: /etc/mecabrc's default may be
# another installed dictionary (juman), whose feature fields differ. $EXPCAP_MECAB_DICDIR overrides.
find_path(EXPCAP_MECAB_IPADIC_DIR sys.dic
  PATHS /var/lib/mecab/dic/ipadic-utf8 /usr/lib/x86_64-linux-gnu/mecab/dic/ipadic-utf8
        /usr/lib/mecab/dic/ipadic-utf8 /usr/local/lib/mecab/dic/ipadic
  NO_DEFAULT_PATH REQUIRED)

expcap_add_library(speech
  SRCS src/kana.cc src/text.cc src/mecab_reader.cc src/timing.cc src/mouth.cc src/population.cc src/population_table.cc src/synth.cc src/sequence.cc src/speak.cc
  PUBLIC_LINK expcap::base expcap::landmarks expcap::caricature nlohmann_json::nlohmann_json
  PRIVATE_LINK ${EXPCAP_MECAB_LIBRARY} ${EXPCAP_ESPEAK_NG_LIBRARY} expcap::capture expcap::viz expcap_opencv
               nlohmann_json::nlohmann_json)
# Library files, not targets, so that the installed export set needs nothing more.
target_include_directories(expcap_speech SYSTEM PRIVATE ${EXPCAP_MECAB_INCLUDE} ${EXPCAP_ESPEAK_NG_INCLUDE})
target_compile_definitions(expcap_speech PRIVATE
  EXPCAP_MECAB_IPADIC_DIR="${EXPCAP_MECAB_IPADIC_DIR}")

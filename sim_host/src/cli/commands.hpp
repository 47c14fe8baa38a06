// The ddfsam_sim commands. Each returns the process exit code: 0 success, 1 solver failure,
// 2 bad input (with a message naming the file and line, or the option).
#pragma once

namespace ddfsam::sim::cli {

int cmdDefault(int argc, char** argv);   // no command: generate, run every method, summarize
int cmdGenerate(int argc, char** argv);  // generate --out DIR [parameters]
int cmdRun(int argc, char** argv);       // run --scenario DIR --out DIR [--method ...]
int cmdImport(int argc, char** argv);    // import mrclam SRC --out DIR | import victoria FILE --robots N --out DIR
int cmdLocal(int argc, char** argv);     // local: one robot's local SAM demo
int cmdBlob(int argc, char** argv);      // blob encode ... | blob inspect FILE
int cmdFootprint(int argc, char** argv); // footprint --slots K --landmarks L (--window W | --poses P) ...

}  // namespace ddfsam::sim::cli

#pragma once
// Shared inside the study (study.cpp, study_ct.cpp, study_write.cpp); not part of its API.
#include <string>
#include <vector>

#include "study.hpp"

namespace ablate::study::detail {

// Names of the families the text refers to.
inline const char* const kConvergence = "trilinear, rays h/2, step h/2, double";

// Number formatting with literal formats (checked by -Wformat): %e, %g and %f at `digits`.
std::string sci(double v, int digits);
std::string gen(double v, int digits);
std::string fix(double v, int digits);

void say(const StudyOptions& o, const std::string& line);
std::string rowLine(const Row& r);

// Which parts of the study a family takes part in, by what it varies.
bool variesRays(Variation v);         // skipped where a case has one ray
bool sweptFine(Variation v);          // swept down to the finest voxel sizes
bool inQuickCt(Variation v);          // run on the CT case in the quick study
bool inRaySpacingTable(Variation v);  // a row of speed_vs_error.md's ray-spacing table

// The state hashes of the 2-thread rows of a case equal the 1-thread ones (and, when
// `values`, so do their values).
ThreadCheck threadCheck(const std::vector<Row>& rows, const std::string& caseName, bool values);

// The CT case's rows and thread check.
void runCtCase(const StudyOptions& o, const std::vector<Family>& families, StudyResult& res);
// The cost of a small beam in a small and a large volume.
void runScaling(const StudyOptions& o, StudyResult& res);

}  // namespace ablate::study::detail

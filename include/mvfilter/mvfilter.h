// mvfilter: two-view outlier rejection for matched feature points, after "Motion Vector for
// Outlier Elimination in Feature Matching and Its Application in SLAM Based Laparoscopic
// Tracking". This header only forwards to the stage headers.
#ifndef MVFILTER_MVFILTER_H_
#define MVFILTER_MVFILTER_H_

#include "mvfilter/epipolar.h"
#include "mvfilter/essential.h"
#include "mvfilter/homography.h"
#include "mvfilter/matching.h"
#include "mvfilter/motion_vector.h"
#include "mvfilter/ransac.h"
#include "mvfilter/refine.h"
#include "mvfilter/rotation_compensation.h"
#include "mvfilter/select.h"
#include "mvfilter/sequence.h"
#include "mvfilter/solvers.h"
#include "mvfilter/types.h"

#endif  // MVFILTER_MVFILTER_H_

"""KISS-ICP voxel size vs pose error on simulated 360-beam scans: drives Loc-A* for 30 s in
two held-out worlds and prints the largest position and yaw errors of the LiDAR odometry.
Run: source env.sh && python scripts/lidar_odometry_voxel_sweep.py  (why voxel_size is 0.1)"""
import numpy as np, math
from glocdiff_ros.sim.agv import AgvSim
from glocdiff_ros.benchmark.runner import scene_world
from glocdiff_ros.sim.pose_sources import LidarOdometryPose
from glocdiff_ros.core.odometry import ScanOdometryConfig
from glocdiff_ros.benchmark.method import LocAStar
from glocdiff_ros.core.controller import PDController, ControllerConfig
for seed in (900001, 900002):
  w = scene_world(seed, 1)
  for vox in (0.05, 0.1, 0.15, 0.25):
    sim = AgvSim(w); ep = w.episodes[0]; sim.reset(ep.start)
    ps = LidarOdometryPose(ScanOdometryConfig(voxel_size=vox)); ps.reset(sim, ep.start, np.random.default_rng(0))
    m = LocAStar(w); m.reset(sim, np.array(ep.goal)); pd = PDController(ControllerConfig())
    errs = []
    for k in range(300):
        wp = m.plan(sim.pose, 0)[1]
        v, om = pd.command(wp, 0.1)
        sim.run(v, om, 0.1)
        e = ps.update(sim)
        errs.append((math.dist(sim.pose[:2], e[:2]), abs(math.remainder(sim.pose[2]-e[2], math.tau))))
    errs = np.array(errs)
    print(seed, vox, "dist", round(sim.distance,1), "max xy err", errs[:,0].max().round(3), "final", errs[-1].round(3), "max yaw", errs[:,1].max().round(3))

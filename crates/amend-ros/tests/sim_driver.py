#!/usr/bin/python3
"""Simulated Kinova JACO2 (j2s7s300) driver node for amend-ros integration tests.

It stands in for kinova-ros's `kinova_arm_driver` as the bridge sees it: the same
topic names, message types (kinova_msgs is generated at runtime from the repo's
.msg files, so md5sums match the real driver) and units (joint_state in rad,
joint_velocity commands in deg/s). kinova-ros moves the arm about one 10 ms control
cycle per command, so a driver must stream them at 100 Hz; this simulation keeps a command
for up to 0.1 s, so that a late tick of a loaded test machine does not jerk the arm.
On top of that it offers test controls a real arm cannot: /sim/push (a person
moving the arm), /sim/fault (bad joint states) and /sim/status (ground truth as
JSON, optionally mirrored to a file), so tests can check what the bridge did.

Usage: sim_driver.py --prefix j2s7s300 --msg-dir DIR --initial q1,...,q7
                     [--rate 100] [--name sim_driver] [--status FILE]
"""
import argparse, json, math, os, sys, threading, time
import xmlrpc.client

import genpy.dynamic
import rosgraph
import rospy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, String

CMD_TIMEOUT = 0.1     # s a velocity command lasts here (kinova-ros: about one 10 ms cycle)
PUSH_SPEED = 0.5      # rad/s per joint while a person pushes the arm
PUSH_TORQUE = 10.0    # N m reported on pushed joints (above the 8 N m Bajcsy et al. detected at)
FAULT_MSGS = 20       # joint states affected by nan/names/stale faults


def parse_args(argv):
    p = argparse.ArgumentParser(description="Simulated Kinova JACO2 driver")
    p.add_argument("--prefix", default="j2s7s300")
    p.add_argument("--msg-dir", required=True, help="dir of kinova_msgs *.msg files")
    p.add_argument("--initial", required=True, help="7 comma-separated joint angles, rad")
    p.add_argument("--rate", type=float, default=100.0)
    p.add_argument("--name", default="sim_driver")
    p.add_argument("--status", default=None, help="file rewritten atomically with status JSON")
    p.add_argument("--fault", choices=["nan", "names", "stale"], default=None,
                   help="start with this fault, kept until /sim/fault says clear")
    # argparse takes "--initial -0.1,..." for an option; glue the value on so it parses.
    fixed, i = [], 0
    while i < len(argv):
        if argv[i] == "--initial" and i + 1 < len(argv):
            fixed.append("--initial=" + argv[i + 1]); i += 2
        else:
            fixed.append(argv[i]); i += 1
    a = p.parse_args(fixed)
    toks = [t.strip() for t in a.initial.split(",")]
    if len(toks) != 7:
        p.error("--initial needs 7 comma-separated values, got %d: %r" % (len(toks), a.initial))
    q = []
    for t in toks:
        try:
            v = float(t)
        except ValueError:
            v = float("nan")
        if not math.isfinite(v):
            p.error("--initial: bad value %r (not a finite float)" % t)
        q.append(v)
    a.initial = q
    if not (math.isfinite(a.rate) and a.rate > 0):
        p.error("--rate: bad value %r (must be a positive finite number)" % a.rate)
    return a


def load_kinova(msg_dir, name):
    # Accept either the .../kinova_msgs/msg directory itself or a root above it.
    path = os.path.join(msg_dir, name + ".msg")
    if not os.path.exists(path):
        path = os.path.join(msg_dir, "kinova_msgs", "msg", name + ".msg")
    try:
        with open(path) as f:
            text = f.read()
    except OSError as e:
        sys.stderr.write("sim_driver.py: cannot read %s: %s\n" % (path, e)); sys.exit(2)
    return genpy.dynamic.generate_dynamic("kinova_msgs/" + name, text)["kinova_msgs/" + name]


class SimDriver:
    def __init__(self, a, JointVelocity, JointAngles):
        self.a, self.JointAngles = a, JointAngles
        self.lock = threading.Lock()
        self.q = list(a.initial)
        self.cmd = [0.0] * 7            # last command, rad/s
        self.cmd_t = -1e9               # monotonic receipt time of last command
        self.last_cmd = None            # last command as received, deg/s
        self.commands = self.nonzero = 0
        self.push_target = None         # q to move to while pushed, else None
        self.push_torque = [0.0] * 7
        self.fault, self.fault_left, self.silent_until = None, 0, 0.0
        if a.fault:
            # A fault from the start lasts until cleared: no valid state has ever been seen.
            self.fault, self.fault_left = a.fault, float("inf")
        d = "/%s_driver" % a.prefix
        self.names = ["%s_joint_%d" % (a.prefix, i) for i in range(1, 8)] + \
                     ["%s_joint_finger_%d" % (a.prefix, i) for i in range(1, 4)]
        self.wrong = ["wrong_joint_%d" % i for i in range(1, 8)] + \
                     ["wrong_joint_finger_%d" % i for i in range(1, 4)]
        self.pub_js = rospy.Publisher(d + "/out/joint_state", JointState, queue_size=10)
        self.pub_tq = rospy.Publisher(d + "/out/joint_torques", JointAngles, queue_size=10)
        self.pub_st = rospy.Publisher("/sim/status", String, queue_size=10)
        self.subs = [rospy.Subscriber(d + "/in/joint_velocity", JointVelocity, self.on_vel, queue_size=10),
                     rospy.Subscriber("/sim/push", Float64MultiArray, self.on_push, queue_size=10),
                     rospy.Subscriber("/sim/fault", String, self.on_fault, queue_size=10)]

    def on_vel(self, m):
        v = [m.joint1, m.joint2, m.joint3, m.joint4, m.joint5, m.joint6, m.joint7]
        with self.lock:
            self.commands += 1
            self.nonzero += any(abs(x) > 1e-9 for x in v)
            self.last_cmd = v
            # A non-finite command is counted and shown but not applied (it would poison q).
            self.cmd = [x * math.pi / 180.0 if math.isfinite(x) else 0.0 for x in v]
            self.cmd_t = time.monotonic()

    def on_push(self, m):
        off = list(m.data)
        with self.lock:
            if not off:
                self.push_target, self.push_torque = None, [0.0] * 7
            elif len(off) == 7 and all(math.isfinite(x) for x in off):
                self.push_target = [q + o for q, o in zip(self.q, off)]
                self.push_torque = [math.copysign(PUSH_TORQUE, o) if o != 0 else 0.0 for o in off]
            else:
                rospy.logwarn("sim_driver: ignoring /sim/push with data %r (need 7 finite or none)", off)

    def on_fault(self, m):
        f = m.data.strip()
        with self.lock:
            if f in ("nan", "names", "stale"):
                self.fault, self.fault_left = f, FAULT_MSGS
            elif f.startswith("silence:"):
                try:
                    s = float(f.split(":", 1)[1])
                except ValueError:
                    s = float("nan")
                if not (math.isfinite(s) and s >= 0):
                    rospy.logwarn("sim_driver: bad silence duration in %r", f); return
                self.fault, self.silent_until = "silence", time.monotonic() + s
            elif f == "clear":
                self.fault, self.fault_left = None, 0
            else:
                rospy.logwarn("sim_driver: unknown fault %r", f)

    def tick(self, dt):
        now = time.monotonic()
        with self.lock:
            if self.push_target is not None:
                # The person's hand wins over any velocity command: move towards the target.
                step = PUSH_SPEED * dt
                vel = [max(-step, min(step, t - q)) / dt for q, t in zip(self.q, self.push_target)]
            elif now - self.cmd_t <= CMD_TIMEOUT:
                vel = list(self.cmd)
            else:
                vel = [0.0] * 7
            self.q = [q + v * dt for q, v in zip(self.q, vel)]
            if self.fault == "silence" and now >= self.silent_until:
                self.fault = None
            fault, q, torque = self.fault, list(self.q), list(self.push_torque)
            if fault in ("nan", "names", "stale"):
                self.fault_left -= 1
                if self.fault_left <= 0:
                    self.fault = None
        stamp = rospy.Time.now()
        if fault != "silence":
            js = JointState()
            js.header.stamp = stamp - rospy.Duration(10.0) if fault == "stale" else stamp
            js.name = self.wrong if fault == "names" else self.names
            js.position = q + [0.0] * 3
            if fault == "nan":
                js.position[2] = float("nan")
            # Reported velocity is the velocity actually applied (= command unless pushed).
            js.velocity = vel + [0.0] * 3
            js.effort = [0.0] * 10
            self.pub_js.publish(js)
        self.pub_tq.publish(self.JointAngles(*torque))

    def status(self):
        with self.lock:
            lc = None if self.last_cmd is None else [x if math.isfinite(x) else None for x in self.last_cmd]
            s = {"q": list(self.q), "commands": self.commands, "nonzero_commands": self.nonzero,
                 "last_command": lc, "pushed": self.push_target is not None,
                 "fault": self.fault, "time": rospy.get_time()}
        text = json.dumps(s)
        self.pub_st.publish(String(text))
        if self.a.status:
            tmp = "%s.tmp.%d" % (self.a.status, os.getpid())
            try:
                with open(tmp, "w") as f:
                    f.write(text + "\n")
                os.replace(tmp, self.a.status)
            except OSError as e:
                rospy.logwarn_throttle(5.0, "sim_driver: cannot write status file: %s" % e)

    def watch_master(self):
        # rospy never re-registers with a restarted master, so new subscribers
        # could not find us. Poll the master; when it comes back (or its pid
        # changes), re-register our topics through the public master API.
        m, known_pid, lost = rosgraph.Master(rospy.get_name()), None, False
        while not rospy.is_shutdown():
            try:
                pid = m.getPid()
            except Exception:
                lost = True
            else:
                if known_pid is not None and (lost or pid != known_pid):
                    self.reregister(m)
                known_pid, lost = pid, False
            time.sleep(1.0)

    def reregister(self, m):
        uri = rospy.get_node_uri()
        try:
            for p in (self.pub_js, self.pub_tq, self.pub_st):
                m.registerPublisher(p.resolved_name, p.type, uri)
            for s in self.subs:
                pubs = m.registerSubscriber(s.resolved_name, s.type, uri)
                # Tell our own node about publishers that registered before us.
                xmlrpc.client.ServerProxy(uri).publisherUpdate(rospy.get_name(), s.resolved_name, pubs)
            rospy.loginfo("sim_driver: re-registered with restarted master")
        except Exception as e:
            rospy.logwarn("sim_driver: re-registration failed: %s", e)


def main():
    a = parse_args(rospy.myargv(sys.argv)[1:])
    JointVelocity = load_kinova(a.msg_dir, "JointVelocity")
    JointAngles = load_kinova(a.msg_dir, "JointAngles")
    rospy.init_node(a.name)
    sim = SimDriver(a, JointVelocity, JointAngles)
    rospy.on_shutdown(lambda: rospy.loginfo("sim_driver: shutting down"))
    threading.Thread(target=sim.watch_master, daemon=True).start()
    rate, last, next_status = rospy.Rate(a.rate), time.monotonic(), 0.0
    try:
        while not rospy.is_shutdown():
            now = time.monotonic()
            # Measured dt, capped so a stalled process cannot jump the arm.
            sim.tick(max(1e-6, min(now - last, CMD_TIMEOUT)))
            last = now
            if now >= next_status:
                sim.status()
                next_status = now + 0.1
            rate.sleep()
    except rospy.ROSInterruptException:
        pass


if __name__ == "__main__":
    main()

"""Scenarios several test modules build the same way."""

import dataclasses

import ptauv
from ptauv.control import LevantObserver, PTBackstepping, PTSMObserver
from ptauv.layout_file import load_layout
from ptauv.model import FaultSchedule
from ptauv.model.currents import OceanCurrent
from ptauv.model.thrusters import ThrusterSystem

STILL = """\
name = "still"
base = "case1_ic1_tc15_levant"
[controller]
kind = "none"
[observer]
kind = "none"
[disturbance]
kind = "none"
[actuator.fault]
k = [0.0, 0.0, 0.0, 0.0, 0.0]
tau_a = [0.0, 0.0, 0.0, 0.0, 0.0]
[vehicle]
z_B = 0.0
"""
"""A vehicle with no controller, no forces and no restoring moment stays exactly at η(0)."""


def levant_case1(**kw):
    """The paper's Case 1 with the implementable Levant observer."""
    return ptauv.Scenario(observer=LevantObserver(), **kw)


def thrusters_current_delay():
    """PT backstepping + PT-SMO on Case 1 with the auv8 thrusters (healthy per-DOF actuators),
    a constant current; pair it with sampled control and a one-sample delay."""
    base = levant_case1()
    return dataclasses.replace(
        base, controller=PTBackstepping(), observer=PTSMObserver(),
        actuator=dataclasses.replace(base.actuator, fault=FaultSchedule.healthy()),
        thrusters=ThrusterSystem.from_layout(load_layout("auv8")),
        current=OceanCurrent(velocity=(0.15, 0.26, 0.0)))

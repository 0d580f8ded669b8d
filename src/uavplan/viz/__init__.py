"""Figures and reports of plans and campaigns. Everything here takes data objects (a Plan, a
campaign's results) and returns bytes or text; nothing reads the store or writes files."""

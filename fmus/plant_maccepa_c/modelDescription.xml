<?xml version="1.0" encoding="UTF-8"?>
<!-- Template: build_fmus.py replaces {GUID} (a hash of this file and the C source) and compiles
     plant_maccepa_c.c with the same GUID. Ports, units, causalities and start values follow the
     contract of plant_maccepa (docs/contract.md). -->
<fmiModelDescription fmiVersion="2.0" modelName="plant_maccepa_c" guid="{GUID}"
    description="MACCEPA series elastic actuator with pendulum/lever load, native C implementation of the plant_maccepa contract (Eqs. 6, 18, 20, 21, 51; Section 5.3 friction)"
    author="sftc-cosim" license="MIT" version="0.1.0" generationTool="sftc-cosim build_fmus.py (C compiler)"
    variableNamingConvention="structured" numberOfEventIndicators="0">
	<CoSimulation modelIdentifier="plant_maccepa_c" needsExecutionTool="false" canHandleVariableCommunicationStepSize="true"
	    canInterpolateInputs="false" maxOutputDerivativeOrder="0" canRunAsynchronuously="false"
	    canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true"
	    canGetAndSetFMUstate="true" canSerializeFMUstate="true" providesDirectionalDerivative="false">
		<SourceFiles>
			<File name="plant_maccepa_c.c"/>
		</SourceFiles>
	</CoSimulation>
	<UnitDefinitions>
		<Unit name="N.m"><BaseUnit kg="1" m="2" s="-2"/></Unit>
		<Unit name="N.m.s/rad"><BaseUnit kg="1" m="2" s="-1" rad="-1"/></Unit>
		<Unit name="N/m"><BaseUnit kg="1" s="-2"/><DisplayUnit name="N/mm" factor="0.001"/></Unit>
		<Unit name="N2.m2"><BaseUnit kg="2" m="4" s="-4"/></Unit>
		<Unit name="kg"><BaseUnit kg="1"/><DisplayUnit name="g" factor="1000.0"/></Unit>
		<Unit name="kg.m2"><BaseUnit kg="1" m="2"/></Unit>
		<Unit name="m"><BaseUnit m="1"/><DisplayUnit name="mm" factor="1000.0"/></Unit>
		<Unit name="m/s2"><BaseUnit m="1" s="-2"/></Unit>
		<Unit name="rad"><BaseUnit rad="1"/><DisplayUnit name="deg" factor="57.29577951308232"/></Unit>
		<Unit name="rad/s"><BaseUnit s="-1" rad="1"/><DisplayUnit name="deg/s" factor="57.29577951308232"/><DisplayUnit name="rpm" factor="9.549296585513721"/></Unit>
		<Unit name="s/rad"><BaseUnit s="1" rad="-1"/></Unit>
	</UnitDefinitions>
	<LogCategories>
		<Category name="logStatusError" description="Log messages with fmi2Error status."/>
		<Category name="logAll" description="Log all messages."/>
	</LogCategories>
	<DefaultExperiment startTime="0" stopTime="10" stepSize="0.001"/>
	<ModelVariables>
		<!-- inputs, held over each communication step -->
		<ScalarVariable name="tau_i" valueReference="0" causality="input" variability="continuous" description="motor torque at the rotation point R, positive along phi_i, Eq. (6b)">
			<Real start="0" unit="N.m"/></ScalarVariable>
		<ScalarVariable name="tau_int" valueReference="1" causality="input" variability="continuous" description="interaction torque on the output; positive drives phi_o below the reference, Eq. (6a)">
			<Real start="0" unit="N.m"/></ScalarVariable>
		<ScalarVariable name="P" valueReference="2" causality="input" variability="continuous" description="true spring pretension P (fault port), Eq. (18)">
			<Real start="0.0038" unit="m" min="0.0" max="0.05"/></ScalarVariable>
		<!-- parameters (Table 1 and the project's documented friction values) -->
		<ScalarVariable name="J_i" valueReference="3" causality="parameter" variability="fixed" description="input-side inertia J_i (Table 1)">
			<Real start="0.00019" unit="kg.m2" min="0.0"/></ScalarVariable>
		<ScalarVariable name="k" valueReference="4" causality="parameter" variability="fixed" description="linear spring stiffness k (Table 1)">
			<Real start="118300" unit="N/m" min="0.0"/></ScalarVariable>
		<ScalarVariable name="L_C" valueReference="5" causality="parameter" variability="fixed" description="lever arm segment length L_C (Table 1)">
			<Real start="0.056" unit="m" min="0.0"/></ScalarVariable>
		<ScalarVariable name="L_D" valueReference="6" causality="parameter" variability="fixed" description="output link length L_D (Table 1)">
			<Real start="0.0645" unit="m" min="0.0"/></ScalarVariable>
		<ScalarVariable name="mu_c" valueReference="7" causality="parameter" variability="fixed" description="Coulomb friction coefficient mu_c, Eq. (21)">
			<Real start="0.3" unit="N.m" min="0.0"/></ScalarVariable>
		<ScalarVariable name="mu_v" valueReference="8" causality="parameter" variability="fixed" description="viscous friction coefficient mu_v, Eq. (21) (Table 1)">
			<Real start="0.2" unit="N.m.s/rad" min="0.0"/></ScalarVariable>
		<ScalarVariable name="S" valueReference="9" causality="parameter" variability="fixed" description="tanh shape factor S of the Coulomb term, Eq. (21)">
			<Real start="10" unit="s/rad" min="0.0"/></ScalarVariable>
		<ScalarVariable name="load" valueReference="10" causality="parameter" variability="fixed" description="output load: 'pendulum' (Eq. 20, hangs at phi_o = 0) or 'lever' (Eq. 51, horizontal at phi_o = 0)">
			<String start="pendulum"/></ScalarVariable>
		<ScalarVariable name="m" valueReference="11" causality="parameter" variability="fixed" description="load mass m">
			<Real start="7" unit="kg" min="0.0"/></ScalarVariable>
		<ScalarVariable name="l" valueReference="12" causality="parameter" variability="fixed" description="distance from the axis to the load's centre of mass l">
			<Real start="0.4" unit="m" min="0.0"/></ScalarVariable>
		<ScalarVariable name="g" valueReference="13" causality="parameter" variability="fixed" description="gravitational acceleration g">
			<Real start="9.81" unit="m/s2" min="0.0"/></ScalarVariable>
		<!-- plant-only unmodelled friction (Section 5.3): tau_u = F_+- exp(-(dphi_i/v_s)^2) tanh(S_u dphi_i) + sigma_u dphi_i -->
		<ScalarVariable name="unmodelled_friction" valueReference="14" causality="parameter" variability="fixed" description="add the direction-dependent Stribeck friction tau_u to the plant only (the controller does not compensate it; Section 5.3)">
			<Boolean start="false"/></ScalarVariable>
		<ScalarVariable name="stribeck_pos" valueReference="15" causality="parameter" variability="fixed" description="unmodelled Stribeck excess F_+ for dphi_i &gt;= 0">
			<Real start="0.1" unit="N.m" min="0.0"/></ScalarVariable>
		<ScalarVariable name="stribeck_neg" valueReference="16" causality="parameter" variability="fixed" description="unmodelled Stribeck excess F_- for dphi_i &lt; 0">
			<Real start="0.4" unit="N.m" min="0.0"/></ScalarVariable>
		<ScalarVariable name="stribeck_speed" valueReference="17" causality="parameter" variability="fixed" description="Stribeck speed v_s of the unmodelled friction (must be &gt; 0 when it is on)">
			<Real start="0.5" unit="rad/s" min="0.0"/></ScalarVariable>
		<ScalarVariable name="stribeck_shape" valueReference="18" causality="parameter" variability="fixed" description="tanh shape factor S_u of the unmodelled friction (must be &gt; 0 when it is on)">
			<Real start="10" unit="s/rad" min="0.0"/></ScalarVariable>
		<ScalarVariable name="stribeck_viscous" valueReference="19" causality="parameter" variability="fixed" description="viscous excess sigma_u of the unmodelled friction over Eq. (21)'s mu_v">
			<Real start="0.6" unit="N.m.s/rad" min="0.0"/></ScalarVariable>
		<ScalarVariable name="noise_variance" valueReference="20" causality="parameter" variability="fixed" description="variance of the Gaussian noise on tau_i_meas (splitmix64 + polar method, seeded by seed)">
			<Real start="0" unit="N2.m2" min="0.0"/></ScalarVariable>
		<ScalarVariable name="seed" valueReference="21" causality="parameter" variability="fixed" description="seed of the measurement-noise generator">
			<Integer start="0"/></ScalarVariable>
		<ScalarVariable name="substeps" valueReference="22" causality="parameter" variability="fixed" description="RK4 sub-steps per communication step">
			<Integer start="20" min="1"/></ScalarVariable>
		<ScalarVariable name="phi_o_0" valueReference="23" causality="parameter" variability="fixed" description="initial output angle">
			<Real start="0" unit="rad"/></ScalarVariable>
		<ScalarVariable name="phi_i_0" valueReference="24" causality="parameter" variability="fixed" description="initial input angle">
			<Real start="0" unit="rad"/></ScalarVariable>
		<ScalarVariable name="dphi_o_0" valueReference="25" causality="parameter" variability="fixed" description="initial output speed">
			<Real start="0" unit="rad/s"/></ScalarVariable>
		<ScalarVariable name="dphi_i_0" valueReference="26" causality="parameter" variability="fixed" description="initial input speed">
			<Real start="0" unit="rad/s"/></ScalarVariable>
		<!-- outputs: the state at t + h after fmi2DoStep(t, h) -->
		<ScalarVariable name="phi_o" valueReference="27" causality="output" variability="continuous" description="output (pendulum) angle, 0 hanging down">
			<Real unit="rad" min="-6.283185307179586" max="6.283185307179586"/></ScalarVariable>
		<ScalarVariable name="phi_i" valueReference="28" causality="output" variability="continuous" description="input (lever arm) angle">
			<Real unit="rad" min="-6.283185307179586" max="6.283185307179586"/></ScalarVariable>
		<ScalarVariable name="dphi_o" valueReference="29" causality="output" variability="continuous" description="output speed">
			<Real unit="rad/s" min="-200.0" max="200.0"/></ScalarVariable>
		<ScalarVariable name="dphi_i" valueReference="30" causality="output" variability="continuous" description="input speed">
			<Real unit="rad/s" min="-200.0" max="200.0"/></ScalarVariable>
		<ScalarVariable name="alpha" valueReference="31" causality="output" variability="continuous" description="deflection alpha = phi_i - phi_o, Eq. (4)">
			<Real unit="rad"/></ScalarVariable>
		<ScalarVariable name="tau_i_meas" valueReference="32" causality="output" variability="continuous" description="strain-gauge measurement of the torque applied over the last step, with bias and noise">
			<Real unit="N.m"/></ScalarVariable>
		<ScalarVariable name="tau_meas_bias" valueReference="33" causality="parameter" variability="fixed" description="constant bias of the torque sensor, added to tau_i_meas (a model mismatch the observer does not know)">
			<Real start="0" unit="N.m"/></ScalarVariable>
	</ModelVariables>
	<ModelStructure>
		<Outputs>
			<Unknown index="28" dependencies=""/>
			<Unknown index="29" dependencies=""/>
			<Unknown index="30" dependencies=""/>
			<Unknown index="31" dependencies=""/>
			<Unknown index="32" dependencies=""/>
			<Unknown index="33" dependencies=""/>
		</Outputs>
		<InitialUnknowns>
			<Unknown index="28"/>
			<Unknown index="29"/>
			<Unknown index="30"/>
			<Unknown index="31"/>
			<Unknown index="32"/>
			<Unknown index="33"/>
		</InitialUnknowns>
	</ModelStructure>
</fmiModelDescription>

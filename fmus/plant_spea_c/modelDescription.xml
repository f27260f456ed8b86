<?xml version="1.0" encoding="UTF-8"?>
<!-- Template: build_fmus.py replaces {GUID} (a hash of this file and the C source) and compiles
     plant_spea_c.c with the same GUID. Model name, ports, value references, units, causalities, ranges
     and start values are those of the q = 3 plant_spea (docs/contract.md); tests/fmus/test_native_spea.py
     compares them with the built plant_spea FMU. -->
<fmiModelDescription fmiVersion="2.0" modelName="plant_spea" guid="{GUID}"
    description="+SPEA: one rigid current-controlled unit and q-1 position-controlled elastic units on a pendulum (q = 3), native C implementation of the plant_spea contract (Eqs. 8, 22-32)"
    author="sftc-cosim" license="MIT" version="0.1.0" generationTool="sftc-cosim build_fmus.py (C compiler)"
    variableNamingConvention="structured" numberOfEventIndicators="0">
	<CoSimulation modelIdentifier="plant_spea_c" needsExecutionTool="false" canHandleVariableCommunicationStepSize="true"
	    canInterpolateInputs="false" maxOutputDerivativeOrder="0" canRunAsynchronuously="false"
	    canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true"
	    canGetAndSetFMUstate="true" canSerializeFMUstate="true" providesDirectionalDerivative="false">
		<SourceFiles>
			<File name="plant_spea_c.c"/>
		</SourceFiles>
	</CoSimulation>
	<UnitDefinitions>
		<Unit name="A">
			<BaseUnit A="1"/>
		</Unit>
		<Unit name="A.s/rad">
			<BaseUnit s="1" A="1" rad="-1"/>
		</Unit>
		<Unit name="A/rad">
			<BaseUnit A="1" rad="-1"/>
		</Unit>
		<Unit name="Hz">
			<BaseUnit s="-1"/>
		</Unit>
		<Unit name="N.m">
			<BaseUnit kg="1" m="2" s="-2"/>
		</Unit>
		<Unit name="N.m.s/rad">
			<BaseUnit kg="1" m="2" s="-1" rad="-1"/>
		</Unit>
		<Unit name="N.m/A">
			<BaseUnit kg="1" m="2" s="-2" A="-1"/>
		</Unit>
		<Unit name="N.m/rad">
			<BaseUnit kg="1" m="2" s="-2" rad="-1"/>
		</Unit>
		<Unit name="kg">
			<BaseUnit kg="1"/>
			<DisplayUnit name="g" factor="1000.0"/>
		</Unit>
		<Unit name="kg.m2">
			<BaseUnit kg="1" m="2"/>
		</Unit>
		<Unit name="m">
			<BaseUnit m="1"/>
			<DisplayUnit name="mm" factor="1000.0"/>
		</Unit>
		<Unit name="m/s2">
			<BaseUnit m="1" s="-2"/>
		</Unit>
		<Unit name="rad">
			<BaseUnit rad="1"/>
			<DisplayUnit name="deg" factor="57.29577951308232"/>
		</Unit>
		<Unit name="rad/s">
			<BaseUnit s="-1" rad="1"/>
			<DisplayUnit name="deg/s" factor="57.29577951308232"/>
			<DisplayUnit name="rpm" factor="9.549296585513721"/>
		</Unit>
		<Unit name="rad2">
			<BaseUnit rad="2"/>
		</Unit>
	</UnitDefinitions>
	<LogCategories>
		<Category name="logStatusError" description="Log messages with fmi2Error status."/>
		<Category name="logAll" description="Log all messages."/>
	</LogCategories>
	<DefaultExperiment startTime="0" stopTime="10" stepSize="0.001"/>
	<ModelVariables>
		<ScalarVariable name="I_q" valueReference="0" description="current of the rigidly coupled motor M_q, Eq. (27)" causality="input" variability="continuous">
			<Real start="0" unit="A" min="-50.0" max="50.0"/>
		</ScalarVariable>
		<ScalarVariable name="phi_d_1" valueReference="1" description="position reference of elastic unit 1 (its drive's setpoint)" causality="input" variability="continuous">
			<Real start="0" unit="rad"/>
		</ScalarVariable>
		<ScalarVariable name="phi_d_2" valueReference="2" description="position reference of elastic unit 2 (its drive's setpoint)" causality="input" variability="continuous">
			<Real start="0" unit="rad"/>
		</ScalarVariable>
		<ScalarVariable name="tau_int" valueReference="3" description="interaction torque on the output; positive drives phi_o below the reference, Eq. (8)" causality="input" variability="continuous">
			<Real start="0" unit="N.m"/>
		</ScalarVariable>
		<ScalarVariable name="k_1" valueReference="4" description="true stiffness of spring 1 (fault port), Eq. (22)" causality="input" variability="continuous">
			<Real start="7.4" unit="N.m/rad" min="0.0" max="1000.0"/>
		</ScalarVariable>
		<ScalarVariable name="k_2" valueReference="5" description="true stiffness of spring 2 (fault port), Eq. (22)" causality="input" variability="continuous">
			<Real start="7.8" unit="N.m/rad" min="0.0" max="1000.0"/>
		</ScalarVariable>
		<ScalarVariable name="J_m" valueReference="6" description="motor + transmission inertia J_m (Table 2)" causality="parameter" variability="fixed">
			<Real start="3.37e-06" unit="kg.m2" min="0.0"/>
		</ScalarVariable>
		<ScalarVariable name="B_m" valueReference="7" description="motor viscous friction B_m (Table 2; mu_v,m of Eq. 25)" causality="parameter" variability="fixed">
			<Real start="6.66e-06" unit="N.m.s/rad" min="0.0"/>
		</ScalarVariable>
		<ScalarVariable name="K_M" valueReference="8" description="motor torque constant K_M (Table 2)" causality="parameter" variability="fixed">
			<Real start="0.0136" unit="N.m/A" min="0.0"/>
		</ScalarVariable>
		<ScalarVariable name="r" valueReference="9" description="transmission reduction ratio r (Table 2)" causality="parameter" variability="fixed">
			<Real start="353" min="0.0"/>
		</ScalarVariable>
		<ScalarVariable name="eta" valueReference="10" description="maximum transmission efficiency eta, Eqs. (28), (32) (Table 2)" causality="parameter" variability="fixed">
			<Real start="0.64" min="0.0" max="1.0"/>
		</ScalarVariable>
		<ScalarVariable name="m" valueReference="11" description="pendulum mass m (Table 2)" causality="parameter" variability="fixed">
			<Real start="6" unit="kg" min="0.0"/>
		</ScalarVariable>
		<ScalarVariable name="l" valueReference="12" description="distance to the pendulum's centre of mass l (Table 2)" causality="parameter" variability="fixed">
			<Real start="0.26" unit="m" min="0.0"/>
		</ScalarVariable>
		<ScalarVariable name="g" valueReference="13" description="gravitational acceleration g" causality="parameter" variability="fixed">
			<Real start="9.81" unit="m/s2" min="0.0"/>
		</ScalarVariable>
		<ScalarVariable name="kp" valueReference="14" description="elastic units' position-loop proportional gain (drive model)" causality="parameter" variability="fixed">
			<Real start="3000" unit="A/rad" min="0.0"/>
		</ScalarVariable>
		<ScalarVariable name="kd" valueReference="15" description="elastic units' position-loop velocity gain (drive model)" causality="parameter" variability="fixed">
			<Real start="26" unit="A.s/rad" min="0.0"/>
		</ScalarVariable>
		<ScalarVariable name="I_max" valueReference="16" description="elastic units' current limit (EPOS 4 50/5 peak: 15 A)" causality="parameter" variability="fixed">
			<Real start="15" unit="A" min="0.0"/>
		</ScalarVariable>
		<ScalarVariable name="encoder_noise_variance" valueReference="17" description="variance of the Gaussian noise on every encoder angle" causality="parameter" variability="fixed">
			<Real start="0" unit="rad2" min="0.0"/>
		</ScalarVariable>
		<ScalarVariable name="speed_filter_hz" valueReference="18" description="cut-off of the first-order filter on the differentiated encoder angles" causality="parameter" variability="fixed">
			<Real start="50" unit="Hz" min="0.0"/>
		</ScalarVariable>
		<ScalarVariable name="seed" valueReference="19" description="seed of the encoder-noise generator" causality="parameter" variability="fixed">
			<Integer start="0"/>
		</ScalarVariable>
		<ScalarVariable name="substeps" valueReference="20" description="RK4 sub-steps per communication step" causality="parameter" variability="fixed">
			<Integer start="10"/>
		</ScalarVariable>
		<ScalarVariable name="phi_o_0" valueReference="21" description="initial output angle" causality="parameter" variability="fixed">
			<Real start="0" unit="rad"/>
		</ScalarVariable>
		<ScalarVariable name="phi_1_0" valueReference="22" description="initial angle of elastic unit 1" causality="parameter" variability="fixed">
			<Real start="0" unit="rad"/>
		</ScalarVariable>
		<ScalarVariable name="phi_2_0" valueReference="23" description="initial angle of elastic unit 2" causality="parameter" variability="fixed">
			<Real start="0" unit="rad"/>
		</ScalarVariable>
		<ScalarVariable name="phi_o" valueReference="24" description="encoder: output angle (pendulum hangs at 0)" causality="output" variability="continuous">
			<Real unit="rad" min="-6.283185307179586" max="6.283185307179586"/>
		</ScalarVariable>
		<ScalarVariable name="phi_1" valueReference="25" description="encoder: angle of elastic unit 1 (output side)" causality="output" variability="continuous">
			<Real unit="rad" min="-6.283185307179586" max="6.283185307179586"/>
		</ScalarVariable>
		<ScalarVariable name="phi_2" valueReference="26" description="encoder: angle of elastic unit 2 (output side)" causality="output" variability="continuous">
			<Real unit="rad" min="-6.283185307179586" max="6.283185307179586"/>
		</ScalarVariable>
		<ScalarVariable name="dphi_o" valueReference="27" description="output speed by low-pass filtered differentiation" causality="output" variability="continuous">
			<Real unit="rad/s" min="-100.0" max="100.0"/>
		</ScalarVariable>
		<ScalarVariable name="dphi_1" valueReference="28" description="speed of elastic unit 1 by low-pass filtered differentiation" causality="output" variability="continuous">
			<Real unit="rad/s" min="-100.0" max="100.0"/>
		</ScalarVariable>
		<ScalarVariable name="dphi_2" valueReference="29" description="speed of elastic unit 2 by low-pass filtered differentiation" causality="output" variability="continuous">
			<Real unit="rad/s" min="-100.0" max="100.0"/>
		</ScalarVariable>
		<ScalarVariable name="I_1" valueReference="30" description="current of elastic motor 1, averaged over the last step" causality="output" variability="continuous">
			<Real unit="A"/>
		</ScalarVariable>
		<ScalarVariable name="I_2" valueReference="31" description="current of elastic motor 2, averaged over the last step" causality="output" variability="continuous">
			<Real unit="A"/>
		</ScalarVariable>
		<ScalarVariable name="tau_o" valueReference="32" description="torque transducer at the output shaft, Eq. (29)" causality="output" variability="continuous">
			<Real unit="N.m"/>
		</ScalarVariable>
		<ScalarVariable name="phi_o_true" valueReference="33" description="true output angle (not a sensor: for evaluation)" causality="output" variability="continuous">
			<Real unit="rad"/>
		</ScalarVariable>
	</ModelVariables>
	<ModelStructure>
		<Outputs>
			<Unknown index="25" dependencies=""/>
			<Unknown index="26" dependencies=""/>
			<Unknown index="27" dependencies=""/>
			<Unknown index="28" dependencies=""/>
			<Unknown index="29" dependencies=""/>
			<Unknown index="30" dependencies=""/>
			<Unknown index="31" dependencies=""/>
			<Unknown index="32" dependencies=""/>
			<Unknown index="33" dependencies=""/>
			<Unknown index="34" dependencies=""/>
		</Outputs>
		<InitialUnknowns>
			<Unknown index="25"/>
			<Unknown index="26"/>
			<Unknown index="27"/>
			<Unknown index="28"/>
			<Unknown index="29"/>
			<Unknown index="30"/>
			<Unknown index="31"/>
			<Unknown index="32"/>
			<Unknown index="33"/>
			<Unknown index="34"/>
		</InitialUnknowns>
	</ModelStructure>
</fmiModelDescription>
